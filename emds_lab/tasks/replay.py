"""Replay a run from its log alone: redraw its figures, or re-run it and compare.

Used by ``emds-lab-replay --plot`` and ``--check``. The config comes from the log's
``config`` metadata record, read as data by :mod:`emds_lab.tasks.log_config` (no
resolvers, no tags, only the project's own components unless the caller allows any
target). Figures go into the folder the caller names and nowhere else: the names a
task builds file names from (``task.name``, ``task.*_file``) are sanitised first and
every path written is checked to lie inside that folder.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig

from emds_lab.log.foxglove import unpack_point_cloud
from emds_lab.log.reader import RunLog

from .log_config import LogConfigError, config_from_text
from .loop import Trajectory
from .replay_check import DEFAULT_TOLERANCE, compare_metrics, compare_states, verdict
from .runner import METRICS_TOPIC, STATE_TOPIC, run_task
from .schemas import validate

_UNSAFE = re.compile(r"[^A-Za-z0-9_.\-]+")


def replay_config(run_log: RunLog, allow_any_target: bool = False
                  ) -> tuple[DictConfig, list[tuple[str, str]]]:
    """The config stored in the log, checked; and the foreign targets it names.

    Returns
    -------
    cfg : DictConfig
        Plain values, nothing left to resolve, only registered targets unless allowed.
    foreign : list of (key, target)
        Targets that are not emds_lab's own (non-empty only with ``allow_any_target``).

    Raises
    ------
    LogConfigError
        No config record, or a config that is refused (the message says why).
    """
    record = run_log.metadata.get("config")
    if not record or "yaml" not in record:
        raise LogConfigError(
            f"{run_log.path}: no 'config' metadata record; was it written by emds-lab?")
    try:
        cfg, foreign = config_from_text(record["yaml"], allow_any_target)
    except LogConfigError as err:
        raise LogConfigError(f"{run_log.path}: {err}") from None
    validate(cfg)
    return cfg, foreign


def config_from_log(run_log: RunLog) -> DictConfig:
    """The checked config stored in the log (see :func:`replay_config`)."""
    return replay_config(run_log)[0]


def safe_name(name: object, default: str = "run") -> str:
    """A file name made from a log value: letters, digits, ``_ . -`` only, no leading dot."""
    text = _UNSAFE.sub("_", str(name)).lstrip(".")[:100]
    return text or default


def trajectory_from_log(run_log: RunLog) -> Trajectory:
    """The loop state rows logged on ``/loop/state``, and the logged point clouds."""
    rows = [m for _, m in run_log.messages(STATE_TOPIC)]
    if not rows:
        raise ValueError(f"{run_log.path}: no messages on {STATE_TOPIC}")
    keys = sorted({k for r in rows for k in (r.get("extra") or {})})

    def arr(name: str) -> np.ndarray:
        try:
            return np.array([np.asarray(r[name], dtype=float) for r in rows])
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{run_log.path}: {STATE_TOPIC} field {name!r} is missing or "
                             f"not numbers of one shape ({type(exc).__name__}: {exc})") from None

    def extra(k: str) -> np.ndarray:
        values = [(r.get("extra") or {}).get(k) for r in rows]
        try:
            return np.array([np.nan if v is None else v for v in values], dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{run_log.path}: {STATE_TOPIC} extra.{k} is not numbers") from None

    return Trajectory(t=arr("t"), x=arr("x"), xdot=arr("xdot"), xdot_des=arr("xdot_des"),
                      s=np.atleast_2d(arr("s").T).T, h=arr("h"), attractor=arr("attractor"),
                      extra={k: extra(k) for k in keys}, clouds=point_clouds(run_log))


def point_clouds(run_log: RunLog) -> dict[str, list[tuple[float, np.ndarray]]]:
    """Every ``foxglove.PointCloud`` of the log by topic, as ``Trajectory.clouds`` holds
    them; a cloud that does not unpack (not packed float32 fields) is left out."""
    clouds: dict[str, list[tuple[float, np.ndarray]]] = {}
    for topic, info in run_log.topics().items():
        if info["schema"] != "foxglove.PointCloud":
            continue
        for t, message in run_log.messages(topic):
            try:
                data = unpack_point_cloud(message)
            except (KeyError, TypeError, ValueError):
                continue
            if data.ndim == 2 and data.shape[1] == 4:
                clouds.setdefault(topic, []).append((t, data))
    return clouds


def _sanitise_task_names(cfg: DictConfig) -> None:
    task = cfg.get("task")
    if not isinstance(task, DictConfig):
        return
    for key in list(task.keys()):
        if key == "name" or str(key).endswith("_file"):
            if isinstance(task[key], str):
                task[key] = safe_name(task[key])


def plot_run(run_log: RunLog, out_dir: str | Path, allow_any_target: bool = False,
             cfg: DictConfig | None = None) -> list[Path]:
    """Redraw the task's figures from the log into ``out_dir``.

    Figures are drawn even if the run itself had them off (``task.plot=false``, as the
    study presets do): that is what this is for.

    Raises
    ------
    ValueError
        If the task reports a file outside ``out_dir`` (nothing the log names can cause
        that after sanitising; this is the last guard).
    """
    if cfg is None:
        cfg, _ = replay_config(run_log, allow_any_target)
    _sanitise_task_names(cfg)
    if "plot" in cfg.task:
        cfg.task.plot = True
    task = instantiate(cfg.task, _convert_="all")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    root = out_dir.resolve()
    paths = task.plots(trajectory_from_log(run_log), out_dir, cfg)
    for path in paths:
        if not Path(path).resolve().is_relative_to(root):
            raise ValueError(f"refusing: the task wrote {path}, outside {out_dir}")
    return paths


def check_run(run_log: RunLog, allow_any_target: bool = False,
              tolerance: float = DEFAULT_TOLERANCE, cfg: DictConfig | None = None
              ) -> dict[str, Any]:
    """Re-run from the stored config and compare it with the log: a verdict.

    Returns
    -------
    dict
        ``ok`` (True only if the rerun has the same ``/loop/state`` rows, every logged
        field within ``tolerance``, equal metrics, and the log is intact),
        ``first_difference`` (``{"topic", "field", "t", "logged", "rerun", "what"}`` or
        None), ``tolerance``, ``rows_logged``, ``rows_rerun``, ``rows_compared``,
        ``max_abs_diff``, ``metrics_compared``, ``salvaged``, ``damaged``,
        ``lost_messages``, ``prefix_ok`` (a log cut short, no metrics: every row it holds
        is reproduced).
    """
    if cfg is None:
        cfg, _ = replay_config(run_log, allow_any_target)
    last = run_log.last_message(METRICS_TOPIC)
    logged_metrics = last[1] if last is not None else None
    if STATE_TOPIC not in run_log.topics():  # a task without a loop (learning): metrics only
        if logged_metrics is None:
            raise ValueError(f"{run_log.path}: neither loop state nor metrics to compare")
        rerun = run_task(cfg, run_dir=None, write_log=False)
        return verdict(run_log, None, compare_metrics(logged_metrics, rerun.metrics,
                                                      tolerance), tolerance)
    every = cfg.log.state_every
    if not isinstance(every, int) or isinstance(every, bool) or not 1 <= every <= 10**6:
        raise LogConfigError(f"{run_log.path}: config key 'log.state_every' is {every!r}, "
                             "expected an integer from 1 to 1000000")
    logged = trajectory_from_log(run_log)
    rerun = run_task(cfg, run_dir=None, write_log=False)
    if rerun.trajectory is None:
        raise ValueError(f"{run_log.path}: the log has {STATE_TOPIC} but the rerun has no loop")
    state = compare_states(logged, rerun.trajectory, every, tolerance, STATE_TOPIC)
    return verdict(run_log, state, compare_metrics(logged_metrics, rerun.metrics, tolerance),
                   tolerance)
