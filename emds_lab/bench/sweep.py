"""Cost of running a sweep: ``emds-lab -m`` with the joblib launcher against its trials.

``run()`` launches the same sweep with Hydra's own machinery (``hydra``: the basic sweeper,
which composes every job in the sweep process before any starts, and the joblib launcher,
which pickles the whole Hydra state for every job and composes it again in the worker) and
with the project's (``emds``: ``hydra/sweeper=emds``, a few representative jobs checked,
each config structure composed once per worker; ``hydra/launcher=local``, the Hydra state
sent to each worker once), one after the other in subprocesses, as a user would
(``CI=true``, so quiet). Per machinery: ``sweep_wall_s`` (whole command),
``sum_trial_wall_s`` (the trials' own times, from ``.complete.json``, measured inside the
workers), ``ideal_wall_s = sum_trial_wall_s / n_workers``, ``overhead_ratio =
sweep_wall_s / ideal_wall_s`` (1.0 is perfect parallel use), ``first_trial_end_s`` (launch
to the first trial's end: how long a user waits for the first sign of progress),
``resume_wall_s`` (the same command again: every trial skipped) and ``failed``. ``gain_*``
compare hydra / emds. Not quick, it also starts the whole 300-trial Experiment-1 study with
each machinery and stops it when its first trial has ended: ``study_first_trial_end_s``
(Hydra's basic sweeper composes all 300 jobs before launching any).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: Quick: 4 short 2-D trials. Full: 40 trials of Experiment 1 that run their whole 30 s.
QUICK_OVERRIDES = ["task=fig1a,fig1b", "seed=0,1", "task.plot=false"]
FULL_OVERRIDES = ["experiment=exp1", "object=cylinder,cross", "condition=emds,lmds",
                  "seed=range(10)", "task.stop_after_grasp=null"]
MACHINERY = {
    "hydra": ["hydra/sweeper=basic", "hydra/launcher=joblib"],
    "emds": ["hydra/sweeper=emds", "hydra/launcher=local"],
}


def _launch(overrides: list[str], sweep_dir: Path, n_jobs: int | None,
            machinery: str) -> float:
    env = {**os.environ, "CI": "true", "MPLBACKEND": "Agg", "HYDRA_FULL_ERROR": "0"}
    args = [sys.executable, "-m", "emds_lab.cli", "-m", *MACHINERY[machinery],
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


STUDY_OVERRIDES = ["experiment=exp1", "task.stop_after_grasp=null"]


def _first_trial_end(overrides: list[str], sweep_dir: Path, machinery: str,
                     timeout_s: float = 900.0) -> float | None:
    """Seconds from launching a sweep until its first trial ends; the sweep is then stopped."""
    env = {**os.environ, "CI": "true", "MPLBACKEND": "Agg", "HYDRA_FULL_ERROR": "0"}
    args = [sys.executable, "-m", "emds_lab.cli", "-m", *MACHINERY[machinery],
            *overrides, f"hydra.sweep.dir={sweep_dir}"]
    start = time.perf_counter()
    proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        while time.perf_counter() - start < timeout_s and proc.poll() is None:
            if next(sweep_dir.glob("*/.trial.json"), None) is not None:
                return round(time.perf_counter() - start, 3)
            time.sleep(0.2)
        return None
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)  # the sweep and its workers (its own session)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()


def _one(overrides: list[str], n_jobs: int | None, machinery: str, tmp: Path) -> dict:
    sweep_dir = tmp / machinery
    launched = time.time()
    wall = _launch(overrides, sweep_dir, n_jobs, machinery)
    markers = [json.loads(p.read_text()) for p in sweep_dir.glob("*/.complete.json")]
    ends = [json.loads(p.read_text())["time"] for p in sweep_dir.glob("*/.trial.json")]
    resume_wall = _launch(overrides, sweep_dir, n_jobs, machinery)
    n_trials = len(ends)
    workers = n_jobs if n_jobs and n_jobs > 0 else (os.cpu_count() or 1)
    workers = min(workers, max(1, n_trials))
    total = sum(float(m["wall_s"]) for m in markers)
    ideal = total / workers
    return {
        "n_trials": n_trials,
        "failed": n_trials - len(markers),
        "n_workers": workers,
        "sweep_wall_s": round(wall, 3),
        "sum_trial_wall_s": round(total, 3),
        "mean_trial_wall_s": round(total / len(markers), 3) if markers else None,
        "ideal_wall_s": round(ideal, 3),
        "overhead_ratio": round(wall / ideal, 3) if ideal > 0 else None,
        "overhead_s": round(wall - ideal, 3),
        "first_trial_end_s": round(min(ends) - launched, 3) if ends else None,
        "resume_wall_s": round(resume_wall, 3),
    }


def run(quick: bool = False, overrides: list[str] | None = None,
        n_jobs: int | None = None) -> dict:
    """Time a sweep with each machinery (see the module docstring).

    Parameters
    ----------
    quick : bool
        A 4-trial 2-D sweep instead of 40 Experiment-1 trials.
    overrides : list of str, optional
        The sweep's overrides.
    n_jobs : int, optional
        Worker processes (default: the launcher's, one per core).
    """
    overrides = overrides or (QUICK_OVERRIDES if quick else FULL_OVERRIDES)
    out: dict = {"overrides": " ".join(overrides)}
    with tempfile.TemporaryDirectory(prefix="emds_bench_sweep_") as tmp:
        for machinery in MACHINERY:
            out[machinery] = _one(overrides, n_jobs, machinery, Path(tmp))
        if not quick and overrides == FULL_OVERRIDES:
            for machinery in MACHINERY:
                out[machinery]["study_first_trial_end_s"] = _first_trial_end(
                    STUDY_OVERRIDES, Path(tmp) / f"study_{machinery}", machinery)
            out["study_overrides"] = " ".join(STUDY_OVERRIDES)
    old, new = out["hydra"], out["emds"]
    for key in ("sweep_wall_s", "overhead_s", "first_trial_end_s", "resume_wall_s",
                "study_first_trial_end_s"):
        if old.get(key) and new.get(key):
            out[f"gain_{key}"] = round(old[key] / new[key], 2)
    return out


__all__ = ["run"]
