"""The one closed loop that every task runs.

::

    obs    = plant.observe()
    belief = estimator.update(obs)              (optional)
    s      = signal.update(obs.t, obs, belief)
    task.on_step(step)                           (e.g. move the attractor to the belief)
    task.on_truth(step, plant.ground_truth())    (metrics, termination, scripted teachers)
    h      = h_s(s);  xdot_des = M(x, h) f(x)
    plant.command(xdot_des, field); plant.step() (field: the DS with this step's h held)
    observers: log, progress
"""

from __future__ import annotations

import gc
import logging
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Protocol

import numpy as np

from emds_lab.ds import EMDS
from emds_lab.types import Belief, Estimator, GroundTruth, Observation, Plant, Signal

log = logging.getLogger(__name__)


@dataclass
class LoopParts:
    """The pluggable parts of the loop."""

    plant: Plant
    ds: EMDS
    signal: Signal
    estimator: Estimator | None = None


@dataclass
class Step:
    """Everything known at one step of the loop (handed to hooks and observers)."""

    k: int
    obs: Observation
    belief: Belief | None
    s: np.ndarray
    h: float = 0.0
    xdot_des: np.ndarray | None = None
    attractor: np.ndarray | None = None
    extra: dict[str, float] = field(default_factory=dict)


class StepObserver(Protocol):
    def on_step(self, step: Step) -> None: ...


@dataclass
class Trajectory:
    """The recorded loop state, one row per step.

    Attributes
    ----------
    t : array, shape (T,)
    x, xdot, xdot_des, attractor : array, shape (T, d)
    s : array, shape (T, m)
    h : array, shape (T,)
    extra : dict of arrays, shape (T,)
    clouds : dict of list of (float, array)
        Point sets recorded at some steps, by log topic (e.g. the particles,
        ``/filter/particles``): ``(t, data)`` with ``data`` of shape (n, 4), the columns
        x, y, z and a value per point (e.g. the weight), as logged (float32 precision).
    """

    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    xdot_des: np.ndarray
    s: np.ndarray
    h: np.ndarray
    attractor: np.ndarray
    extra: dict[str, np.ndarray]
    clouds: dict[str, list[tuple[float, np.ndarray]]] = field(default_factory=dict)

    @classmethod
    def from_steps(cls, steps: list[Step]) -> Trajectory:
        keys = sorted({k for st in steps for k in st.extra})
        return cls(
            t=np.array([st.obs.t for st in steps]),
            x=np.array([st.obs.x for st in steps]),
            xdot=np.array([st.obs.xdot for st in steps]),
            xdot_des=np.array([st.xdot_des for st in steps]),
            s=np.array([st.s for st in steps]),
            h=np.array([st.h for st in steps]),
            attractor=np.array([st.attractor for st in steps]),
            extra={k: np.array([st.extra.get(k, np.nan) for st in steps]) for k in keys},
        )


def first_time(t: np.ndarray, condition: np.ndarray) -> float | None:
    """The first time at which ``condition`` holds, or None.

    Parameters
    ----------
    t : array, shape (T,)
    condition : array of bool, shape (T,)
    """
    idx = np.flatnonzero(condition)
    return float(t[idx[0]]) if idx.size else None


class StepHook(Protocol):
    """The task's part of the loop.

    ``on_step`` is its control logic (e.g. the attractor); it gets the observation and
    the belief, not the ground truth. ``on_truth`` gets the plant's
    :class:`~emds_lab.types.GroundTruth`, explicitly, for metrics, termination and
    scripted teachers.
    """

    def on_step(self, step: Step, parts: LoopParts) -> None: ...

    def on_truth(self, step: Step, truth: GroundTruth, parts: LoopParts) -> None: ...


def run_loop(
    parts: LoopParts,
    duration: float,
    x0: np.ndarray | None = None,
    hook: StepHook | None = None,
    observers: list[StepObserver] = (),
    should_stop: Callable[[Step], bool] | None = None,
) -> Trajectory:
    """Run the loop for ``duration`` seconds of plant time.

    Parameters
    ----------
    parts : LoopParts
    duration : float
        Seconds; the loop runs ``round(duration / plant.dt)`` steps and records one more
        row at the final state.
    x0 : array, shape (d,), optional
        Initial state handed to ``plant.reset``.
    hook : StepHook, optional
        Task logic run after s is known and before the DS is evaluated: ``on_step``, then
        ``on_truth`` with ``plant.ground_truth()``.
    observers : list of objects with ``on_step(step)``
        Called after the DS is evaluated (logging, progress); those with a ``flush()``
        have it called when the loop ends, however it ends.
    should_stop : callable, optional
        Ends the run early when it returns True.
    """
    plant, signal, estimator = parts.plant, parts.signal, parts.estimator
    n_steps = int(round(duration / plant.dt))
    signal.reset()
    obs = plant.reset(x0)
    if estimator is not None:
        estimator.reset()
    steps: list[Step] = []
    try:
        _run_steps(parts, n_steps, obs, hook, observers, should_stop, steps)
    except BaseException:  # Ctrl-C or an error: keep what the observers hold, then re-raise
        _flush(observers, keep_going=True)
        raise
    _flush(observers)
    return Trajectory.from_steps(steps)


def _flush(observers: list[StepObserver], keep_going: bool = False) -> None:
    """Call ``flush()`` of the observers that have one. ``keep_going``: a failing flush is
    logged, not raised (the loop's own exception is the one to report)."""
    for observer in observers:
        flush = getattr(observer, "flush", None)
        if flush is None:
            continue
        try:
            flush()
        except Exception:
            if not keep_going:
                raise
            log.exception("flushing %s after the loop failed", type(observer).__name__)


def _run_steps(parts: LoopParts, n_steps: int, obs: Any, hook: StepHook | None,
               observers: list[StepObserver], should_stop: Callable[[Step], bool] | None,
               steps: list[Step]) -> None:
    """The steps of :func:`run_loop`, appended to ``steps``."""
    plant, ds, signal, estimator = parts.plant, parts.ds, parts.signal, parts.estimator
    with _setup_frozen():
        for k in range(n_steps + 1):
            belief = estimator.update(obs) if estimator is not None else None
            s = np.atleast_1d(np.asarray(signal.update(obs.t, obs, belief), dtype=float))
            step = Step(k=k, obs=obs, belief=belief, s=s)
            if hook is not None:
                hook.on_step(step, parts)
                hook.on_truth(step, plant.ground_truth(), parts)
            step.h = float(ds.h(s))
            step.xdot_des = ds.velocity_at_h(obs.x, step.h)
            step.attractor = ds.attractor.copy()
            steps.append(step)
            for observer in observers:
                observer.on_step(step)
            if k == n_steps or (should_stop is not None and should_stop(step)):
                break
            plant.command(step.xdot_des, lambda x, h=step.h: ds.velocity_at_h(x, h))
            plant.step()
            obs = plant.observe()


@contextmanager
def _setup_frozen() -> Iterator[None]:
    """Keep what exists before the loop out of the garbage collector's full passes.

    Everything alive when the loop starts (world, models, config: about 2e5 objects)
    outlives it; each full collection walks all of it (about one per logged 30-s trial).
    ``gc.freeze`` parks those objects for the loop and
    ``gc.unfreeze`` returns them after, so a sweep worker that runs many trials frees each
    trial's objects as before. Nothing is frozen if something else froze objects already.
    """
    if gc.get_freeze_count():
        yield
        return
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def jsonable(value: Any) -> Any:
    """numpy scalars and arrays to plain Python (for JSON)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value
