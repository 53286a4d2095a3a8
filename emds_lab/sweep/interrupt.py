"""Stop a sweep cleanly on Ctrl-C or SIGTERM: every trial complete or marked interrupted.

Two sides:

*The sweep process* (the one that runs the launcher): :func:`install_sweep_handlers` (from
the ``SweepProgress`` callback) turns SIGINT and SIGTERM into: forward SIGTERM to the
worker processes, wait up to :data:`SWEEP_GRACE_S` for them to close their trial, then
raise ``KeyboardInterrupt`` so the launcher (joblib/loky) kills what is left.
:func:`mark_unfinished` then records ``interrupted`` in every run directory this sweep
started that holds no outcome (a worker killed before it could), and ``emds-lab`` exits
with status 130 and no traceback.

*A trial* (in a worker or in the sweep process): :func:`trial_guard` makes SIGTERM a
``KeyboardInterrupt`` while the trial runs, so ``run_task`` closes its ``run.mcap`` and
:func:`emds_lab.sweep.guard.run_trial` writes ``.trial.json`` with status
``interrupted``. A worker also watches its parent: if the sweep process dies (even by
SIGKILL) the worker interrupts its trial the same way and exits within about
:data:`WORKER_GRACE_S` seconds instead of running on as an orphan.
"""

from __future__ import annotations

import logging
import os
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from emds_lab.log.interrupts import hold_interrupt

from .trial import COMPLETE_FILE, STATUS_FILE, read_status, write_status

log = logging.getLogger(__name__)

INTERRUPTED = "interrupted"
WORKER_GRACE_S = 5.0  # an orphaned worker's time to close its trial before it exits anyway
# the sweep's wait for its workers to close their trials: longer, because a worker killed
# before it closes leaves a run.mcap without its summary (seen once at load 6 on 2 cores)
SWEEP_GRACE_S = 15.0
_WATCH_PERIOD_S = 0.25


# --- trial side ---------------------------------------------------------------------------
class _TrialSignals:
    signum: int | None = None  # the signal that interrupted the running trial
    closing = False  # the trial is already closing: further signals only recorded
    watchdog: threading.Thread | None = None


def _raise_interrupt(signum: int, frame: Any) -> None:
    if hold_interrupt(signum):  # inside the MCAP writer: raised when the record is done
        _TrialSignals.closing = True
        if signum != signal.SIGINT:
            _TrialSignals.signum = signum
        return
    if _TrialSignals.closing:
        _TrialSignals.signum = _TrialSignals.signum or signum
        return
    _TrialSignals.closing = True
    if signum != signal.SIGINT:
        _TrialSignals.signum = signum
    raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(_WATCH_PERIOD_S)
    log.warning("the sweep process %d is gone; interrupting this worker's trial", parent)
    try:
        os.kill(os.getpid(), signal.SIGTERM)  # the trial's handler, or the default: exit
    except OSError:
        pass
    time.sleep(WORKER_GRACE_S)
    os._exit(143)


def _start_parent_watchdog() -> None:
    if _TrialSignals.watchdog is not None and _TrialSignals.watchdog.is_alive():
        return
    parent = os.getppid()
    if parent <= 1:
        return
    _TrialSignals.watchdog = threading.Thread(target=_watch_parent, args=(parent,),
                                              daemon=True, name="emds-sweep-parent-watch")
    _TrialSignals.watchdog.start()


@contextmanager
def trial_guard(worker: bool) -> Iterator[None]:
    """While a trial runs: SIGTERM raises KeyboardInterrupt (unless the process already has
    its own handler), and in a worker a watchdog interrupts the trial if the parent dies.

    Parameters
    ----------
    worker : bool
        True in a launcher worker process (not the process that runs the sweep).
    """
    installed: dict[int, Any] = {}
    if threading.current_thread() is threading.main_thread():
        defaults = {signal.SIGTERM: (signal.SIG_DFL, None),
                    signal.SIGINT: (signal.default_int_handler, signal.SIG_DFL, None)}
        for signum, default in defaults.items():
            previous = signal.getsignal(signum)
            if previous in default:
                signal.signal(signum, _raise_interrupt)
                installed[signum] = previous
    if worker:
        _start_parent_watchdog()
    _TrialSignals.signum, _TrialSignals.closing = None, False
    try:
        yield
    finally:
        for signum, previous in installed.items():
            signal.signal(signum, previous if previous is not None else signal.SIG_DFL)


def closing() -> None:
    """The running trial is being recorded as interrupted: later signals only wait."""
    _TrialSignals.closing = True


def exit_if_terminated() -> None:
    """After an interrupted trial recorded itself: a worker told to terminate exits now."""
    signum = _TrialSignals.signum
    if signum is not None and os.getpid() != _SweepState.pid:
        for handler in logging.getLogger().handlers:
            try:
                handler.flush()
            except Exception:  # noqa: BLE001 - exiting anyway
                pass
        os._exit(128 + signum)


# --- sweep side ---------------------------------------------------------------------------
class _SweepState:
    pid: int | None = None  # the sweep process
    sweep_dir: Path | None = None
    started: float = 0.0
    handling = False
    resume: str = ""


def _children() -> list[int]:
    """Pids of this process's worker children (Linux /proc; empty elsewhere). The
    resource trackers of loky and multiprocessing are left out: they ignore SIGTERM and
    exit by themselves once the sweep process is gone."""
    me, found = os.getpid(), []
    try:
        entries = os.listdir("/proc")
    except OSError:
        return found
    for name in entries:
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat", "rb") as fh:
                stat = fh.read().decode(errors="replace")
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if len(fields) > 1 and int(fields[1]) == me and fields[0] != "Z":
            try:
                with open(f"/proc/{name}/cmdline", "rb") as fh:
                    if b"resource_tracker" in fh.read():
                        continue
            except OSError:
                continue
            found.append(int(name))
    return found


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            stat = fh.read().decode(errors="replace")
    except OSError:
        return False
    return stat[stat.rindex(")") + 2:].split()[0] != "Z"


def _on_sweep_signal(signum: int, frame: Any) -> None:
    if _SweepState.handling:  # a second Ctrl-C: stop waiting
        raise KeyboardInterrupt
    _SweepState.handling = True
    name = signal.Signals(signum).name
    workers = _children()
    log.warning("%s: stopping the sweep; %d worker process(es) close their trials", name,
                len(workers))
    for pid in workers:
        try:
            os.kill(pid, signal.SIGTERM)
        except OSError:
            pass
    deadline = time.monotonic() + SWEEP_GRACE_S
    while time.monotonic() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.05)
    if hold_interrupt(signum):  # a trial in this process is inside the MCAP writer
        return
    raise KeyboardInterrupt(name)


def is_worker() -> bool:
    """True unless this is the process that runs the sweep (or no sweep runs here)."""
    return os.getpid() != _SweepState.pid


def resume_hint() -> str:
    """The command that resumes the interrupted sweep ('' if unknown)."""
    return _SweepState.resume


def install_sweep_handlers(sweep_dir: Path, resume: str = "") -> None:
    """In the sweep process: SIGINT/SIGTERM stop the workers gracefully, then interrupt."""
    _SweepState.resume = resume
    _SweepState.pid, _SweepState.sweep_dir = os.getpid(), Path(sweep_dir)
    _SweepState.started, _SweepState.handling = time.time(), False
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _on_sweep_signal)
        signal.signal(signal.SIGTERM, _on_sweep_signal)


def mark_unfinished() -> tuple[int, int]:
    """Record ``interrupted`` in every run dir this sweep started that holds no outcome.

    Returns
    -------
    (n_interrupted, n_completed) : tuple of int
        Trials of this sweep marked (or found) interrupted, and completed ones.
    """
    root, since = _SweepState.sweep_dir, _SweepState.started
    if root is None or not root.is_dir():
        return 0, 0
    n_interrupted = n_completed = 0
    for overrides in root.glob("**/.hydra/overrides.yaml"):
        run_dir = overrides.parent.parent
        try:
            started_now = overrides.stat().st_mtime >= since - 1.0
        except OSError:
            continue
        status = read_status(run_dir)
        recorded = status is not None and status.time >= since
        if recorded and status.status in ("completed", "skipped"):
            n_completed += 1
            continue
        if not started_now or (run_dir / COMPLETE_FILE).is_file():
            continue
        if recorded:  # failed in this sweep: keep that outcome
            continue
        if _status_text(run_dir) != INTERRUPTED:
            write_status(run_dir, INTERRUPTED, _overrides(overrides),
                         error="the sweep was interrupted before this trial recorded an "
                               "outcome")
        n_interrupted += 1
    return n_interrupted, n_completed


def _overrides(path: Path) -> list[str]:
    import yaml

    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError):
        return []
    return [str(o) for o in data] if isinstance(data, list) else []


def _status_text(run_dir: Path) -> str | None:
    import json

    try:
        return json.loads((run_dir / STATUS_FILE).read_text()).get("status")
    except (OSError, ValueError, AttributeError):
        return None


__all__ = ["INTERRUPTED", "closing", "exit_if_terminated", "install_sweep_handlers", "is_worker",
           "mark_unfinished", "resume_hint", "trial_guard"]
