"""Replay a run from its log alone: redraw its figures, or re-run it and compare.

Used by ``emds-lab-replay --plot`` and ``--check``. Only logs of this format version
(:data:`emds_lab.log.FORMAT_VERSION`) with each metadata record once are replayed. The
config comes from the log's ``config`` metadata record, read as data by
:mod:`emds_lab.replay.logged_config` (no resolvers, no tags, only the project's own
components unless the caller allows any target). Figures go into the folder the caller
names and nowhere else: the names a task builds file names from (``task.name``,
``task.*_file``) are sanitised first and every path written is checked to lie inside that
folder. ``--check`` reruns into a temporary directory, with its log, at the run's log level,
and compares the two logs (:mod:`emds_lab.replay.check`).
"""

from __future__ import annotations

import copy
import logging
import re
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig, open_dict

from emds_lab.log import FORMAT_VERSION
from emds_lab.log.foxglove import unpack_point_cloud
from emds_lab.log.reader import RunLog, read_run
from emds_lab.tasks.errors import ConfigError
from emds_lab.tasks.loop import Trajectory
from emds_lab.tasks.runner import STATE_TOPIC, run_task
from emds_lab.tasks.validation import validate

from .check import DEFAULT_TOLERANCE, LogCompareError, check_metadata_names, compare_logs
from .logged_config import LogConfigError, config_from_text

_UNSAFE = re.compile(r"[^A-Za-z0-9_.\-]+")
_LEVELS = ("DEBUG", "INFO", "WARNING", "ERROR", "CRITICAL")


class RerunError(RuntimeError):
    """The rerun of a log raised; the message names the error and where its traceback is."""


class LogFormatError(ValueError):
    """The log records another format version than :data:`emds_lab.log.FORMAT_VERSION`."""


def check_format_version(run_log: RunLog) -> None:
    """Refuse a log whose ``run`` record names another format version (or none, read as 0).

    Raises
    ------
    LogFormatError
        ``"<path>: log format version 0, this emds_lab reads version 1"``.
    """
    found = (run_log.metadata.get("run") or {}).get("format_version", "0")
    if found != str(FORMAT_VERSION):
        shown = found if found.isdecimal() and len(found) < 12 else repr(found[:40])
        raise LogFormatError(f"{run_log.path}: log format version {shown}, this "
                             f"emds_lab reads version {FORMAT_VERSION}")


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
    LogCompareError
        A metadata record appears twice.
    LogFormatError
        The log is of another format version (:func:`check_format_version`).
    LogConfigError
        No config record, or a config that is refused (the message says why).
    """
    check_metadata_names(run_log)
    check_format_version(run_log)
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


def rerun_config(cfg: DictConfig) -> DictConfig:
    """The config of the rerun: the logged one with its log written and no live view (what
    the live view serves is what the log holds), the file names it builds sanitised."""
    cfg = copy.deepcopy(cfg)
    _sanitise_task_names(cfg)
    with open_dict(cfg):
        if not isinstance(cfg.get("log"), DictConfig):
            cfg.log = {}
        cfg.log.enabled = True
        cfg.log.live = False
    return cfg


def _log_level(run_log: RunLog) -> int:
    """The level of the ``emds_lab`` loggers of the run (its ``/log`` lines depend on it)."""
    name = (run_log.metadata.get("run") or {}).get("log_level")
    level = logging.getLevelName(name) if isinstance(name, str) else None
    if not isinstance(level, int) or name not in _LEVELS:
        raise LogCompareError(f"{run_log.path}: the run record's log_level is {name!r}, "
                              f"expected one of {', '.join(_LEVELS)}")
    return level


@contextmanager
def _level(level: int) -> Iterator[None]:
    logger = logging.getLogger("emds_lab")
    before = logger.level
    logger.setLevel(level)
    try:
        yield
    finally:
        logger.setLevel(before)


def check_run(run_log: RunLog, allow_any_target: bool = False,
              tolerance: float = DEFAULT_TOLERANCE, cfg: DictConfig | None = None
              ) -> dict[str, Any]:
    """Re-run from the stored config, with its log, and compare everything the logs record.

    The rerun runs in a temporary directory, removed afterwards; if the rerun fails, its
    directory is kept: ``error.txt`` and its log hold the traceback.

    Returns
    -------
    dict
        The verdict of :func:`emds_lab.replay.check.compare_logs`.

    Raises
    ------
    RerunError
        The rerun raised (the message names the error and where its traceback is).
    LogCompareError
        The log cannot be compared in full.
    """
    if cfg is None:
        cfg, _ = replay_config(run_log, allow_any_target)
    level = _log_level(run_log)
    work = Path(tempfile.mkdtemp(prefix="emds-lab-replay-"))
    keep = False
    try:
        try:
            with _level(level):
                run_task(rerun_config(cfg), run_dir=work, write_log=True)
        except ConfigError:
            raise
        except Exception as exc:
            keep = True
            raise RerunError(f"{run_log.path}: the rerun failed ({type(exc).__name__}: "
                             f"{exc}); its traceback is in {work / 'error.txt'}") from None
        return compare_logs(run_log, read_run(work / "run.mcap"), tolerance)
    finally:
        if not keep:
            shutil.rmtree(work, ignore_errors=True)
