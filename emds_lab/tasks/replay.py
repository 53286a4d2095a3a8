"""Replay a run from its log alone: redraw its figures, or re-run it and compare.

Used by ``emds-lab-replay --plot`` and ``--check``. The config comes from the log's
``config`` metadata record; only the project's own components are instantiated from it
unless the caller allows any target.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from emds_lab.log.reader import RunLog

from .legacy_targets import upgrade_targets
from .loop import Trajectory
from .runner import STATE_TOPIC, run_task
from .schemas import check_targets


def config_from_log(run_log: RunLog) -> DictConfig:
    """The resolved config stored in the log (YAML, parsed as data), with the components
    renamed since the log was written under their current names (:mod:`.legacy_targets`)."""
    record = run_log.metadata.get("config")
    if not record or "yaml" not in record:
        raise ValueError(
            f"{run_log.path}: no 'config' metadata record; was it written by emds-lab?"
        )
    cfg = OmegaConf.create(record["yaml"])
    if not isinstance(cfg, DictConfig):
        raise ValueError(f"{run_log.path}: the stored config is not a mapping")
    return upgrade_targets(cfg)


def trajectory_from_log(run_log: RunLog) -> Trajectory:
    """The loop state rows logged on ``/loop/state``."""
    rows = [m for _, m in run_log.messages(STATE_TOPIC)]
    if not rows:
        raise ValueError(f"{run_log.path}: no messages on {STATE_TOPIC}")
    keys = sorted({k for r in rows for k in r.get("extra", {})})

    def arr(name: str) -> np.ndarray:
        return np.array([np.asarray(r[name], dtype=float) for r in rows])

    return Trajectory(
        t=arr("t"),
        x=arr("x"),
        xdot=arr("xdot"),
        xdot_des=arr("xdot_des"),
        s=np.atleast_2d(arr("s").T).T,
        h=arr("h"),
        attractor=arr("attractor"),
        extra={
            k: np.array([r.get("extra", {}).get(k, np.nan) for r in rows], dtype=float)
            for k in keys
        },
    )


def plot_run(run_log: RunLog, out_dir: str | Path, allow_any_target: bool = False) -> list[Path]:
    """Redraw the task's figures from the log into ``out_dir``.

    Figures are drawn even if the run itself had them off (``task.plot=false``, as the
    study presets do): that is what this is for.
    """
    cfg = config_from_log(run_log)
    check_targets(cfg, allow_any_target)
    if "plot" in cfg.task:
        cfg.task.plot = True
    task = instantiate(cfg.task, _convert_="all")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return task.plots(trajectory_from_log(run_log), out_dir, cfg)


def check_run(run_log: RunLog, allow_any_target: bool = False) -> dict[str, Any]:
    """Re-run from the stored config and compare the state trajectory with the logged one.

    Returns
    -------
    dict
        ``max_abs_diff`` (largest |x_logged - x_rerun| over the rows both have; 0 for a
        deterministic rerun), ``rows_compared``, ``rows_logged``, ``salvaged``.
    """
    cfg = config_from_log(run_log)
    check_targets(cfg, allow_any_target)
    if STATE_TOPIC not in run_log.topics():  # a task without a loop (learning): compare metrics
        return _check_metrics(run_log, run_task(cfg, run_dir=None, write_log=False).metrics)
    logged = trajectory_from_log(run_log)
    rerun = run_task(cfg, run_dir=None, write_log=False).trajectory
    every = max(1, int(cfg.log.state_every))
    rerun_x = rerun.x[::every]
    n = min(len(logged.x), len(rerun_x))
    diff = float(np.max(np.abs(logged.x[:n] - rerun_x[:n]))) if n else float("nan")
    return {
        "max_abs_diff": diff,
        "rows_compared": n,
        "rows_logged": len(logged.x),
        "rows_rerun": len(rerun_x),
        "salvaged": run_log.salvaged,
    }


def _check_metrics(run_log: RunLog, rerun: dict[str, Any]) -> dict[str, Any]:
    """Largest difference of the numeric metrics (wall-clock timings excluded)."""
    last = run_log.last_message("/metrics")
    if last is None:
        raise ValueError(f"{run_log.path}: neither loop state nor metrics to compare")
    logged = last[1]
    keys = [
        k
        for k, v in logged.items()
        if isinstance(v, (int, float))
        and not isinstance(v, bool)
        and not k.endswith("time_s")
        and isinstance(rerun.get(k), (int, float))
    ]
    diff = max((abs(float(logged[k]) - float(rerun[k])) for k in keys), default=float("nan"))
    return {"max_abs_diff": diff, "metrics_compared": len(keys), "salvaged": run_log.salvaged}
