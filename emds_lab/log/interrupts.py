"""Signals held while the main thread is inside a RunLogger call.

A Ctrl-C or SIGTERM that lands in the middle of writing an MCAP record would leave the
file half-closed. The sweep's signal handlers (:mod:`emds_lab.sweep.interrupt`) ask
:func:`hold_interrupt` first; a held interrupt is raised as ``KeyboardInterrupt`` as soon
as the RunLogger call is complete. Standard library only, so a handler can import it
without loading the writer (the Foxglove SDK, numpy).
"""

from __future__ import annotations

import threading


class _Held:
    busy = 0  # main-thread RunLogger calls under way
    signum: int | None = None


_MAIN = threading.main_thread().ident


def hold_interrupt(signum: int) -> bool:
    """For a signal handler: True (and the interrupt is held) if the main thread is inside
    a RunLogger call; it is raised as KeyboardInterrupt when that call is complete."""
    if _Held.busy and threading.get_ident() == _MAIN:
        _Held.signum = signum
        return True
    return False


class _Section:
    """Counts a main-thread RunLogger call; raises a held interrupt at its end."""

    __slots__ = ("main",)

    def __enter__(self) -> None:
        self.main = threading.get_ident() == _MAIN
        if self.main:
            _Held.busy += 1

    def __exit__(self, *exc: object) -> None:
        if self.main:
            _Held.busy -= 1
            if exc[0] is None and _Held.signum is not None and not _Held.busy:
                signum, _Held.signum = _Held.signum, None
                raise KeyboardInterrupt(f"signal {signum}, held until the log call was done")
