"""Sweep-level progress: trials done / total, failures, skips, ETA.

The monitor runs in the sweep process (the one that calls the launcher) and watches the
sweep directory for the ``.trial.json`` files each trial writes when it ends
(:mod:`emds_lab.sweep.trial`). Watching files rather than launcher internals makes it work
the same with the basic, joblib, submitit and ray launchers, whose workers are other
processes or machines.

In a terminal it draws a tqdm bar on stderr; without a terminal, or with ``CI=true``, it is
quiet and only logs one summary line at the end. :class:`TrialProgress` is the per-trial
bar (plant time of one long run) for a loop observer list.
"""

from __future__ import annotations

import atexit
import logging
import math
import os
import shutil
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from omegaconf import DictConfig, OmegaConf

from .expand import sweep_values
from .trial import STATUS_FILE, read_status

log = logging.getLogger(__name__)


def interactive(stream: TextIO | None = None) -> bool:
    """True when progress bars should be drawn: ``stream`` (stderr) is a TTY and not in CI."""
    stream = sys.stderr if stream is None else stream
    in_ci = os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")
    return not in_ci and hasattr(stream, "isatty") and stream.isatty()


#: Sweepers that expand a multirun into the cartesian product of its sweep overrides.
PRODUCT_SWEEPERS = ("BasicSweeper", "EMDSSweeper")


def count_trials(
    task_overrides: list[str], sweeper_params: dict[str, Any] | None = None
) -> int | None:
    """Number of jobs the basic (or emds) sweeper makes of these overrides, or None if unknown.

    Parameters
    ----------
    task_overrides : list of str
        ``hydra.overrides.task`` of the multirun, e.g. ``["seed=range(3)", "od.A=5,10"]``.
    sweeper_params : dict, optional
        ``hydra.sweeper.params`` (sweep values set in config files).
    """
    params = [f"{k}={v}" for k, v in (sweeper_params or {}).items()]
    try:
        values = sweep_values([*params, *task_overrides])
    except Exception:  # glob sweeps, other sweepers' syntax: the total is unknown
        return None
    return math.prod(len(v) for v in values.values())


def count_from_config(config: DictConfig) -> int | None:
    """Number of trials of a multirun config (None unless a cartesian-product sweeper,
    :data:`PRODUCT_SWEEPERS`, runs it)."""
    sweeper = OmegaConf.select(config, "hydra.sweeper._target_", default="")
    if not str(sweeper).endswith(PRODUCT_SWEEPERS):
        return None
    overrides = OmegaConf.to_container(config.hydra.overrides.task, resolve=False)
    params = OmegaConf.select(config, "hydra.sweeper.params", default=None)
    params = OmegaConf.to_container(params, resolve=False) if params is not None else None
    return count_trials(list(overrides), params)


@dataclass
class SweepCounts:
    """Outcomes of the trials that ended since the monitor started."""

    completed: int = 0
    failed: int = 0
    skipped: int = 0
    failed_dirs: list[Path] = field(default_factory=list)

    @property
    def done(self) -> int:
        return self.completed + self.failed + self.skipped


def scan(sweep_dir: Path, since: float) -> SweepCounts:
    """Count the trial outcomes under ``sweep_dir`` recorded at or after time ``since``."""
    counts = SweepCounts()
    if not sweep_dir.is_dir():
        return counts
    for path in sorted(sweep_dir.glob(f"**/{STATUS_FILE}")):
        status = read_status(path.parent)
        if status is None or status.time < since:
            continue
        if status.status == "completed":
            counts.completed += 1
        elif status.status == "skipped":
            counts.skipped += 1
        else:
            counts.failed += 1
            counts.failed_dirs.append(path.parent)
    return counts


class SweepMonitor:
    """Watches a sweep directory and shows progress until :meth:`stop`.

    Parameters
    ----------
    sweep_dir : Path
    total : int or None
        Number of trials, if known.
    show_bar : bool
        Draw a tqdm bar (on stderr); otherwise only the final summary is logged.
    poll_s : float
        Seconds between scans of the sweep directory.
    """

    def __init__(
        self, sweep_dir: Path, total: int | None, show_bar: bool, poll_s: float = 1.0
    ) -> None:
        self.sweep_dir, self.total, self.show_bar, self.poll_s = sweep_dir, total, show_bar, poll_s
        self.start_time = time.time()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._bar: Any = None
        self.counts = SweepCounts()

    def start(self) -> SweepMonitor:
        if self.show_bar:
            from tqdm import tqdm

            size = shutil.get_terminal_size((100, 20))  # tqdm draws nothing on a 0 x 0 tty
            self._bar = tqdm(
                total=self.total,
                desc="sweep",
                unit="trial",
                file=sys.stderr,
                ncols=min(size.columns, 120),
                nrows=size.lines,
            )
            self._thread = threading.Thread(target=self._loop, name="sweep-progress", daemon=True)
            self._thread.start()
        return self

    def _update(self) -> None:
        # Trials that end within the same second as the start still count.
        self.counts = scan(self.sweep_dir, self.start_time - 1.0)
        if self._bar is not None:
            if self.counts.done > self._bar.n:  # update() keeps tqdm's rate, hence its ETA
                self._bar.update(self.counts.done - self._bar.n)
            self._bar.set_postfix(
                failed=self.counts.failed, skipped=self.counts.skipped, refresh=False
            )
            self._bar.refresh()

    def _loop(self) -> None:
        while not self._stop.wait(self.poll_s):
            self._update()

    def stop(self) -> SweepCounts:
        """Stop watching, close the bar, log the summary and return the counts."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self._update()
        if self._bar is not None:
            self._bar.close()
        c, elapsed = self.counts, time.time() - self.start_time
        total = f" of {self.total}" if self.total is not None else ""
        log.info(
            "sweep %s: %d%s trials ended in %.1f s (%d completed, %d failed, %d skipped)",
            self.sweep_dir,
            c.done,
            total,
            elapsed,
            c.completed,
            c.failed,
            c.skipped,
        )
        for path in c.failed_dirs:
            status = read_status(path)
            log.error("failed trial %s: %s", path.name, status.error if status else "?")
        if c.failed:
            log.info(
                "the other trials went on; after fixing, run the same command with "
                "hydra.sweep.dir=%s to run only what is not complete",
                self.sweep_dir,
            )
        return c


class TrialProgress:
    """Loop observer: a bar of plant time for one long trial, in a terminal only.

    Meant for ``run_loop(..., observers=[...])`` of a single run (not inside a sweep,
    where the sweep bar is shown). Closes itself when the plant time reaches ``duration``.

    Parameters
    ----------
    duration : float
        Plant seconds of the trial (the bar's total).
    desc : str
    stream : text stream, optional
        Where to draw (default stderr). Drawn only if :func:`interactive` says so for it,
        unless ``force``.
    """

    def __init__(
        self,
        duration: float,
        desc: str = "trial",
        stream: TextIO | None = None,
        force: bool = False,
    ) -> None:
        self.duration = float(duration)
        stream = sys.stderr if stream is None else stream
        self._bar: Any = None
        if force or interactive(stream):
            from tqdm import tqdm

            size = shutil.get_terminal_size((100, 20))
            self._bar = tqdm(
                total=round(self.duration, 3),
                desc=desc,
                unit="s",
                file=stream,
                ncols=min(size.columns, 120),
                nrows=size.lines,
                bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s plant time [{elapsed}<{remaining}]",
            )

    @property
    def active(self) -> bool:
        return self._bar is not None

    def on_step(self, step: Any) -> None:
        if self._bar is None:
            return
        t = min(float(step.obs.t), self.duration)
        self._bar.update(t - self._bar.n)
        if t >= self.duration - 1e-9:
            self.close()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


_ACTIVE: SweepMonitor | None = None


def start_monitor(config: DictConfig) -> SweepMonitor:
    """Start the monitor of a multirun (from its Hydra config); stopped at exit at the latest."""
    global _ACTIVE
    stop_monitor()
    sweep_dir = Path(str(config.hydra.sweep.dir))
    _ACTIVE = SweepMonitor(sweep_dir, count_from_config(config), interactive()).start()
    atexit.register(stop_monitor)  # the multirun ends by an exception when a trial failed
    return _ACTIVE


def stop_monitor() -> SweepCounts | None:
    """Stop the active monitor, if any (idempotent)."""
    global _ACTIVE
    monitor, _ACTIVE = _ACTIVE, None
    return monitor.stop() if monitor is not None else None


__all__ = [
    "PRODUCT_SWEEPERS",
    "SweepCounts",
    "SweepMonitor",
    "TrialProgress",
    "count_from_config",
    "count_trials",
    "interactive",
    "scan",
    "start_monitor",
    "stop_monitor",
]
