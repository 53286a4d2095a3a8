"""One trial of a sweep: its config hash, its completion marker and its status record.

A trial's run directory holds, beside what :func:`emds_lab.tasks.runner.run_task` writes:

``.complete.json``
    Written last, only after ``metrics.json``: the SHA-256 of the trial's config
    (:func:`config_hash`) and of ``metrics.json``, the trial's wall time, its overrides and
    the package version. A run directory is *complete* for a config when this marker
    exists, names the same config hash and ``metrics.json`` still has the recorded hash.
    A rerun of the sweep skips complete trials; nothing else in the directory is touched.
``.trial.json``
    The outcome of the latest attempt: ``completed``, ``failed`` (with the error message)
    or ``skipped``, and when. The sweep progress bar counts these files.

The config hash covers the resolved config the task sees (Hydra's own ``hydra`` node is
not part of it) minus :data:`IGNORED_KEYS`, so changing a run-dir-only setting or the
rerun flag does not invalidate a finished trial, while changing any task value does.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

import emds_lab

COMPLETE_FILE = ".complete.json"
STATUS_FILE = ".trial.json"
METRICS_FILE = "metrics.json"
ERROR_FILE = "error.txt"
#: Top-level config keys that do not change what a trial computes.
IGNORED_KEYS = ("sweep",)
#: Files of an earlier attempt removed before a trial runs again.
STALE_FILES = (COMPLETE_FILE, METRICS_FILE, ERROR_FILE)


class TrialFailed(RuntimeError):
    """A sweep trial raised; the message names the trial, the error and where the traceback is.

    It carries only a string so that every launcher (joblib, submitit, ray) can send it back
    to the sweep process, whatever the original exception was.
    """


@dataclass(frozen=True)
class TrialStatus:
    """The latest attempt of a trial, as read from ``.trial.json``."""

    status: str  # "completed" | "failed" | "skipped"
    time: float
    wall_s: float | None = None
    error: str | None = None


def config_hash(cfg: DictConfig) -> str:
    """SHA-256 (hex) of the resolved config minus :data:`IGNORED_KEYS`.

    Parameters
    ----------
    cfg : DictConfig
        The config the task function receives (without the ``hydra`` node).
    """
    data = OmegaConf.to_container(cfg, resolve=True, throw_on_missing=False)
    assert isinstance(data, dict)
    for key in (*IGNORED_KEYS, "hydra"):
        data.pop(key, None)
    text = json.dumps(data, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def rerun_requested(cfg: DictConfig) -> bool:
    """True when the config sets ``sweep.rerun`` (``sweep.rerun=true`` on the command line)."""
    value = OmegaConf.select(cfg, "sweep.rerun", default=False)
    if not isinstance(value, bool):
        raise ValueError(f"config key 'sweep.rerun' must be true or false, got {value!r}")
    return value


def _file_hash(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _write_json(path: Path, data: dict[str, Any]) -> None:
    """Write JSON atomically (a reader never sees half a file)."""
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    os.replace(tmp, path)


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def incomplete_reason(run_dir: Path, cfg_hash: str) -> str | None:
    """Why ``run_dir`` does not hold a finished trial of the config with hash ``cfg_hash``
    (None when it does)."""
    marker = _read_json(run_dir / COMPLETE_FILE)
    metrics = run_dir / METRICS_FILE
    if marker is None:
        return f"no {COMPLETE_FILE}"
    if marker.get("config_sha256") != cfg_hash:
        return "the config changed since it completed"
    if not metrics.is_file() or marker.get("metrics_sha256") != _file_hash(metrics):
        return f"{METRICS_FILE} is missing or was changed since it completed"
    return None


def is_complete(run_dir: Path, cfg_hash: str) -> bool:
    """Whether ``run_dir`` holds a finished trial of the config with hash ``cfg_hash``."""
    return incomplete_reason(run_dir, cfg_hash) is None


def clear_stale(run_dir: Path) -> None:
    """Remove the result files of an earlier attempt so they cannot be mistaken for this one's."""
    for name in STALE_FILES:
        (run_dir / name).unlink(missing_ok=True)


def write_status(
    run_dir: Path,
    status: str,
    overrides: list[str],
    wall_s: float | None = None,
    error: str | None = None,
) -> None:
    """Record the outcome of this attempt in ``run_dir/.trial.json``."""
    _write_json(
        run_dir / STATUS_FILE,
        {
            "status": status,
            "time": time.time(),
            "wall_s": wall_s,
            "error": error,
            "overrides": overrides,
        },
    )


def mark_complete(run_dir: Path, cfg_hash: str, overrides: list[str], wall_s: float) -> None:
    """Write ``.complete.json`` (after ``metrics.json``) and the ``completed`` status."""
    _write_json(
        run_dir / COMPLETE_FILE,
        {
            "config_sha256": cfg_hash,
            "metrics_sha256": _file_hash(run_dir / METRICS_FILE),
            "wall_s": wall_s,
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "overrides": overrides,
            "emds_lab_version": emds_lab.__version__,
            "host": socket.gethostname(),
        },
    )
    write_status(run_dir, "completed", overrides, wall_s=wall_s)


def read_status(run_dir: Path) -> TrialStatus | None:
    """The latest attempt recorded in ``run_dir``, or None."""
    data = _read_json(run_dir / STATUS_FILE)
    if data is None or data.get("status") not in ("completed", "failed", "skipped"):
        return None
    return TrialStatus(
        data["status"], float(data.get("time") or 0.0), data.get("wall_s"), data.get("error")
    )


def read_complete(run_dir: Path) -> dict[str, Any] | None:
    """The ``.complete.json`` marker of ``run_dir``, or None."""
    return _read_json(run_dir / COMPLETE_FILE)


__all__ = [
    "COMPLETE_FILE",
    "STATUS_FILE",
    "TrialFailed",
    "TrialStatus",
    "clear_stale",
    "config_hash",
    "incomplete_reason",
    "is_complete",
    "mark_complete",
    "read_complete",
    "read_status",
    "rerun_requested",
    "write_status",
]
