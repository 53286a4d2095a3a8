"""Wall time of the Experiment-1 study with trials that run their whole 30 s.

``run()`` launches ``emds-lab -m experiment=exp1 task.stop_after_grasp=null seed=range(n)``
(3 objects x 2 conditions x ``n`` dev seeds) with the project's sweeper and launcher, as a
user would (a subprocess, ``CI=true``), and reports what :mod:`emds_lab.bench.sweep` reports
for one machinery (sweep wall time, the trials' own times, overhead, time to the first
trial's end, resume) plus ``study_300_wall_s_extrapolated``: the 300-trial study's wall time
scaled from this one by the number of trials (the per-worker start-up is paid once either
way, so this slightly overestimates); then the same with the other measurement model
(``live``: live clone queries). Quick: 1 seed (6 trials) of 10 s, no ``live``. Dev seeds
only.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from emds_lab.bench.sweep import _one

N_STUDY = 300


#: The filter's other measurement model (live clone queries), run after the shipped one.
LIVE = ["estimator.measurement=live"]


def _study(overrides: list[str], n_jobs: int | None) -> dict:
    with tempfile.TemporaryDirectory(prefix="emds_bench_study_") as tmp:
        out = _one(overrides, n_jobs, "emds", Path(tmp))
    out["overrides"] = " ".join(overrides)
    if out["n_trials"]:
        out["study_300_wall_s_extrapolated"] = round(
            out["sweep_wall_s"] * N_STUDY / out["n_trials"], 1)
    return out


def run(quick: bool = False, seeds: int = 10, n_jobs: int | None = None) -> dict:
    """The shipped config (``default``), then (not quick) ``live``: live clone queries, and
    ``ratio_sweep_wall_live`` (live's sweep wall time over the default's). ``quick``: one
    seed (6 trials) of 10 s, the default only."""
    seeds = 1 if quick else int(seeds)
    overrides = ["experiment=exp1", "task.stop_after_grasp=null", f"seed=range({seeds})"]
    if quick:
        overrides.append("task.duration=10")
    out = {"default": _study(overrides, n_jobs)}
    if not quick:
        out["live"] = _study(overrides + LIVE, n_jobs)
        out["ratio_sweep_wall_live"] = round(out["live"]["sweep_wall_s"]
                                             / out["default"]["sweep_wall_s"], 2)
    return out


__all__ = ["run"]
