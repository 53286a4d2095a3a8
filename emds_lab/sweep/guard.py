"""Run one sweep trial with resume and failure isolation around it.

:func:`run_trial` is what ``emds-lab -m`` calls for every job: it skips a trial whose run
directory is already complete for the same config, otherwise runs it, records the outcome
(:mod:`emds_lab.sweep.trial`) and turns any exception into a :class:`TrialFailed` that the
launcher hands back to Hydra, so the other trials of the sweep go on.
"""

from __future__ import annotations

import json
import logging
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from omegaconf import DictConfig

from .interrupt import INTERRUPTED, closing, exit_if_terminated, is_worker, trial_guard
from .trial import (
    COMPLETE_FILE,
    ERROR_FILE,
    METRICS_FILE,
    TrialFailed,
    clear_stale,
    config_hash,
    incomplete_reason,
    mark_complete,
    read_complete,
    rerun_requested,
    write_status,
)

log = logging.getLogger(__name__)

RunFunction = Callable[[DictConfig, Path], dict[str, Any]]


@dataclass(frozen=True)
class TrialOutcome:
    """What a trial returned: its metrics, ``completed`` or ``skipped``, its own wall time."""

    metrics: dict[str, Any]
    status: str
    wall_s: float | None


def run_trial(cfg: DictConfig, run_dir: Path, run: RunFunction, overrides: list[str],
              label: str) -> TrialOutcome:
    """Run (or skip) one trial of a sweep.

    Parameters
    ----------
    cfg : DictConfig
        The trial's composed config (without the ``hydra`` node).
    run_dir : Path
        The trial's run directory (Hydra's ``runtime.output_dir``).
    run : callable ``(cfg, run_dir) -> metrics``
        Runs the task and writes ``metrics.json``; may raise.
    overrides : list of str
        The trial's command-line overrides, recorded with its outcome.
    label : str
        Names the trial in messages (e.g. the job number).

    Raises
    ------
    TrialFailed
        When ``run`` raised: the error is in ``run_dir/error.txt`` and ``.trial.json``.
    KeyboardInterrupt
        On Ctrl-C or SIGTERM (or when the sweep process died): ``run_task`` has closed
        ``run.mcap`` and ``.trial.json`` says ``interrupted``. A worker process told to
        terminate exits right after recording that.
    """
    cfg_hash, rerun = config_hash(cfg), rerun_requested(cfg)
    reason = incomplete_reason(run_dir, cfg_hash)
    if reason is None and not rerun:
        write_status(run_dir, "skipped", overrides)
        marker = read_complete(run_dir) or {}
        log.info("trial %s skipped: %s is complete for this config", label, run_dir)
        metrics = json.loads((run_dir / METRICS_FILE).read_text())
        return TrialOutcome(metrics, "skipped", marker.get("wall_s"))
    if reason is not None and (run_dir / COMPLETE_FILE).exists():
        log.info("trial %s runs again: %s", label, reason)
    clear_stale(run_dir)
    start = time.perf_counter()
    try:
        with trial_guard(worker=is_worker()):
            try:
                metrics = run(cfg, run_dir)
            except KeyboardInterrupt:
                closing()
                write_status(run_dir, INTERRUPTED, overrides,
                             wall_s=time.perf_counter() - start, error="interrupted")
                log.warning("trial %s interrupted; %s marked %s", label, run_dir, INTERRUPTED)
                exit_if_terminated()
                raise
    except Exception as err:
        wall_s = time.perf_counter() - start
        message = f"{type(err).__name__}: {err}"
        error_file = run_dir / ERROR_FILE
        if not error_file.is_file():  # raised before the task could record it
            error_file.write_text(traceback.format_exc())
        write_status(run_dir, "failed", overrides, wall_s=wall_s, error=message)
        raise TrialFailed(f"trial {label} ({' '.join(overrides)}) failed: {message} "
                          f"[traceback in {error_file}]") from None
    wall_s = time.perf_counter() - start
    mark_complete(run_dir, cfg_hash, overrides, wall_s)
    return TrialOutcome(metrics, "completed", wall_s)


__all__ = ["TrialOutcome", "run_trial"]
