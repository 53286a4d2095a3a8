"""Wall time of the Experiment-1 study with trials that run their whole 30 s.

``run()`` launches ``emds-lab -m experiment=exp1 task.stop_after_grasp=null seed=range(n)``
(3 objects x 2 conditions x ``n`` dev seeds) with the project's sweeper and launcher, as a
user would (a subprocess, ``CI=true``), and reports what :mod:`emds_lab.bench.sweep` reports
for one machinery (sweep wall time, the trials' own times, overhead, time to the first
trial's end, resume) plus ``study_300_wall_s_extrapolated``: the 300-trial study's wall time
scaled from this one by the number of trials (the per-worker start-up is paid once either
way, so this slightly overestimates). Quick: 2 seeds (12 trials). Dev seeds only.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from emds_lab.bench.sweep import _one

N_STUDY = 300


def run(quick: bool = False, seeds: int = 10, n_jobs: int | None = None) -> dict:
    seeds = 2 if quick else int(seeds)
    overrides = ["experiment=exp1", "task.stop_after_grasp=null", f"seed=range({seeds})"]
    with tempfile.TemporaryDirectory(prefix="emds_bench_study_") as tmp:
        out = _one(overrides, n_jobs, "emds", Path(tmp))
    out["overrides"] = " ".join(overrides)
    if out["n_trials"]:
        out["study_300_wall_s_extrapolated"] = round(
            out["sweep_wall_s"] * N_STUDY / out["n_trials"], 1)
    return out


__all__ = ["run"]
