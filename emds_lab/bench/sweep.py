"""Cost of running a sweep: ``emds-lab -m`` with the joblib launcher against its trials.

``run()`` launches a sweep in a subprocess (as a user would, with ``CI=true`` so it is
quiet), times it end to end, and reads each trial's own wall time from its
``.complete.json``. It then runs the same command again into the same sweep directory,
where every trial is skipped: that time is the fixed cost of the machinery (interpreter
and Hydra start-up, worker processes, resume checks).

Figures: ``sweep_wall_s`` (whole command), ``sum_trial_wall_s`` (sum of the trials' own
times, measured inside the workers, so under the same load), ``n_workers``,
``ideal_wall_s = sum_trial_wall_s / n_workers``, ``overhead_ratio = sweep_wall_s /
ideal_wall_s`` (1.0 is perfect parallel use), ``speedup = sum_trial_wall_s /
sweep_wall_s``, ``resume_wall_s`` (all skipped), ``resume_per_trial_s`` and ``failed``
(trials that failed).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: Default sweep: the 2-D figures, 1-5 s of wall time each (Experiment 1 replaces them).
QUICK_OVERRIDES = ["task=fig1a,fig1b", "seed=0,1"]
FULL_OVERRIDES = ["task=fig1a,fig1b,fig1c,fig1d", "seed=range(4)"]


def _launch(overrides: list[str], sweep_dir: Path, n_jobs: int | None) -> float:
    env = {**os.environ, "CI": "true", "MPLBACKEND": "Agg", "HYDRA_FULL_ERROR": "0"}
    args = [sys.executable, "-m", "emds_lab.cli.main", "-m", "hydra/launcher=local",
            *overrides, f"hydra.sweep.dir={sweep_dir}"]
    if n_jobs is not None:
        args.append(f"hydra.launcher.n_jobs={n_jobs}")
    start = time.perf_counter()
    proc = subprocess.run(args, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - start
    if proc.returncode not in (0, 1):  # 1: some trial failed (counted below)
        raise RuntimeError(f"sweep {' '.join(args)} exited with {proc.returncode}:\n"
                           f"{proc.stderr[-2000:]}")
    return wall


def run(quick: bool = False, overrides: list[str] | None = None,
        n_jobs: int | None = None) -> dict:
    """Time a sweep with the joblib launcher against the sum of its trials' wall times.

    Parameters
    ----------
    quick : bool
        A 4-trial sweep instead of 16.
    overrides : list of str, optional
        The sweep's overrides (e.g. Experiment 1's); default: Fig. 1 tasks and seeds.
    n_jobs : int, optional
        Worker processes (default: the launcher's, one per core).
    """
    overrides = overrides or (QUICK_OVERRIDES if quick else FULL_OVERRIDES)
    with tempfile.TemporaryDirectory(prefix="emds_bench_sweep_") as tmp:
        sweep_dir = Path(tmp) / "sweep"
        wall = _launch(overrides, sweep_dir, n_jobs)
        markers = [json.loads(p.read_text()) for p in sweep_dir.glob("*/.complete.json")]
        n_trials = len(list(sweep_dir.glob("*/.trial.json")))
        resume_wall = _launch(overrides, sweep_dir, n_jobs)
    trial_walls = [float(m["wall_s"]) for m in markers]
    workers = n_jobs if n_jobs and n_jobs > 0 else (os.cpu_count() or 1)
    workers = min(workers, max(1, n_trials))
    total = sum(trial_walls)
    ideal = total / workers
    return {
        "overrides": " ".join(overrides),
        "n_trials": n_trials,
        "failed": n_trials - len(markers),
        "n_workers": workers,
        "sweep_wall_s": round(wall, 3),
        "sum_trial_wall_s": round(total, 3),
        "mean_trial_wall_s": round(total / len(trial_walls), 3) if trial_walls else None,
        "ideal_wall_s": round(ideal, 3),
        "overhead_ratio": round(wall / ideal, 3) if ideal > 0 else None,
        "speedup": round(total / wall, 3) if wall > 0 else None,
        "resume_wall_s": round(resume_wall, 3),
        "resume_per_trial_s": round(resume_wall / n_trials, 3) if n_trials else None,
    }


__all__ = ["run"]
