"""Whether rollouts of a velocity field reach its attractor: the check every learner shares.

:func:`converges` integrates a batch of starts and reports, per start, whether it reached
the attractor, when, and how close it came. GP-MDS's rollout guard, the benchmarks'
"random starts converge" counts and the tests all call it; what differs between them is
spelled out in its arguments (integrator, step schedule, early stops).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

__all__ = ["ConvergenceReport", "converges"]

METHODS = ("rk4", "euler")
_CHECK_EVERY = 20  # steps between the checks that every start is within the tolerance
_MERGE = 20.0  # handed-over starts within settle_radius / _MERGE of each other go on as one


@dataclass(frozen=True)
class ConvergenceReport:
    """Outcome of :func:`converges` for n starts.

    Attributes
    ----------
    reached : array of bool, shape (n,)
        The start ended within the tolerance (or the settle radius) of the attractor.
    time : array, shape (n,)
        Time at which it first came within the tolerance; NaN if it never did.
    closest, farthest : array, shape (n,)
        The least and the largest distance to the attractor along the rollout (the start
        included).
    final : array, shape (n,)
        Distance to the attractor where its integration stopped (inf: it diverged).
    miss : float
        0 if every start converged; else the distance of the farthest start judged not to
        converge (inf if one diverged).
    """

    reached: np.ndarray
    time: np.ndarray
    closest: np.ndarray
    farthest: np.ndarray
    final: np.ndarray
    miss: float

    @property
    def fraction(self) -> float:
        """Fraction of the starts that reached the attractor."""
        return float(np.mean(self.reached)) if self.reached.size else 1.0

    @property
    def all(self) -> bool:
        """Every start converged."""
        return self.miss == 0.0


class _Record:
    """Per-start figures, filled in while the starts are integrated."""

    def __init__(self, n: int) -> None:
        self.reached = np.zeros(n, bool)
        self.time = np.full(n, np.nan)
        self.closest = np.full(n, np.inf)
        self.farthest = np.zeros(n)
        self.final = np.full(n, np.inf)

    def see(self, ids: np.ndarray, dist: np.ndarray, t: np.ndarray, tol: float) -> None:
        self.closest[ids] = np.minimum(self.closest[ids], dist)
        self.farthest[ids] = np.maximum(self.farthest[ids], dist)
        new = np.isnan(self.time[ids]) & (dist < tol)
        self.time[ids[new]] = t[new]

    def end(self, ids: np.ndarray, dist: np.ndarray, reached: np.ndarray | bool) -> None:
        self.final[ids] = dist
        self.reached[ids] = reached

    def report(self, miss: float) -> ConvergenceReport:
        return ConvergenceReport(self.reached, self.time, self.closest, self.farthest,
                                 self.final, float(miss))


def converges(
    field: Any,
    starts: np.ndarray,
    dt: float,
    *,
    attractor: np.ndarray,
    tolerance: float,
    max_time: float | None = None,
    max_steps: int | None = None,
    method: str = "rk4",
    coarse_step: float | None = None,
    handoff_radius: float = 0.0,
    settle_radius: float = 0.0,
    stop_early: float | None = None,
) -> ConvergenceReport:
    """Integrate the starts and report which reach the attractor.

    Parameters
    ----------
    field : callable or estimator
        ``field(X)`` with X shape (n, d) gives velocities (n, d); an object with
        ``predict`` (a fitted learner) is called through it. Rows are independent.
    starts : array, shape (n, d)
    dt : float
        Integration step (e.g. the demonstrations' sampling step).
    attractor : array, shape (d,)
    tolerance : float
        A start converged if it ends within this distance of the attractor.
    max_time, max_steps : float or int
        Horizon: ``ceil(max_time / step)`` steps, or ``max_steps`` steps of ``dt``
        (exactly one of the two).
    method : {"rk4", "euler"}
        Classical Runge-Kutta or explicit Euler.
    coarse_step : float, optional
        Step used until a start comes within ``handoff_radius``; from its last position
        outside that radius it goes on at ``dt`` (starts within ``settle_radius / 20`` of
        each other as one). None or not above dt: ``dt`` throughout.
    handoff_radius : float
        Radius of the coarse-to-fine hand-over (with ``coarse_step``).
    settle_radius : float
        A start within this distance of the attractor counts as converged and is no longer
        integrated (right when the ball is invariant under the field, e.g. where it is a
        stable linear system's); 0: every start runs to the horizon.
    stop_early : float, optional
        A time window: stop once every start is within the tolerance (checked every 20
        steps), or once every start still out moved too little over the last window to
        arrive in the time left (with the fine step: once one such start is found). A
        non-finite position then stops the integration (``miss`` inf). None: run to the
        horizon; a diverging start is set to inf and the others go on.

    Returns
    -------
    ConvergenceReport
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if (max_time is None) == (max_steps is None):
        raise ValueError("give exactly one of max_time and max_steps")
    f = field.predict if hasattr(field, "predict") else field
    P = np.array(starts, dtype=float)
    x_star = np.asarray(attractor, dtype=float)
    record = _Record(len(P))
    ids = np.arange(len(P))
    coarse = dt if coarse_step is None else coarse_step
    fine = coarse > dt and handoff_radius > settle_radius
    run = _Run(f, method, x_star, tolerance, max_time, max_steps, settle_radius, stop_early,
               record)
    miss, near, near_ids, t_near = run(P, ids, coarse, handoff_radius if fine else settle_radius,
                                       every=True, t0=0.0)
    if miss or not len(near):
        return record.report(miss)
    # starts that arrive together are one: one per cell of settle_radius / _MERGE goes on
    _, first, inverse = np.unique(np.floor(near / (settle_radius / _MERGE)), axis=0,
                                  return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    rep = rank[inverse.reshape(-1)]  # each handed start's representative
    lead = np.sort(first)
    sub = _Record(len(lead))
    run.record = sub
    miss = run(near[lead], np.arange(len(lead)), dt, settle_radius, every=False,
               t0=t_near[lead])[0]
    record.reached[near_ids] = sub.reached[rep]
    record.final[near_ids] = sub.final[rep]
    record.closest[near_ids] = np.minimum(record.closest[near_ids], sub.closest[rep])
    record.farthest[near_ids] = np.maximum(record.farthest[near_ids], sub.farthest[rep])
    later = np.isnan(record.time[near_ids])
    record.time[near_ids[later]] = sub.time[rep][later]
    return record.report(miss)


def _stuck(P, before, dist, tol, windows_left, every=True) -> float | None:
    """The verdict without the remaining steps, when it cannot change: every start farther
    than ``tol`` from the attractor moved, over the last window, too little to come within
    ``tol`` in the ``windows_left`` at that pace (a start trapped at a sink). Returns the
    farthest such start's distance, or None (integrate on). With ``every=False`` one stuck
    start is enough."""
    out = dist >= tol
    if not np.any(out):
        return None
    moved = np.linalg.norm(P[out] - before[out], axis=1)
    stuck = moved * (windows_left + 1.0) < dist[out] - tol
    if np.all(stuck) if every else np.any(stuck):
        return float(dist[out][stuck].max())
    return None


@dataclass
class _Run:
    """One pass of fixed-step integration over a batch of starts (see :func:`converges`)."""

    field: Callable[[np.ndarray], np.ndarray]
    method: str
    x_star: np.ndarray
    tol: float
    max_time: float | None
    max_steps: int | None
    settle: float
    window: float | None
    record: _Record

    def step(self, P: np.ndarray, h: float) -> np.ndarray:
        f = self.field
        k1 = f(P)
        if self.method == "euler":
            return P + h * k1
        k2 = f(P + 0.5 * h * k1)
        k3 = f(P + 0.5 * h * k2)
        k4 = f(P + h * k3)
        return P + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def __call__(self, P, ids, h, handoff, every, t0):
        """``(miss, handed, handed_ids, handed_times)``: integrate at step h; a start is
        done once within the settle radius, and handed on (its position before the step)
        once within ``handoff`` (> settle) instead."""
        rec, tol, t0 = self.record, self.tol, np.broadcast_to(np.asarray(t0, float), ids.shape)
        n_steps = self.max_steps if self.max_time is None else int(np.ceil(self.max_time / h))
        per = None if self.window is None else max(1, int(round(self.window / h)))
        last = P.copy()  # positions one window ago, per start (ids index the batch)
        dist = np.linalg.norm(P - self.x_star, axis=1)
        t_start = t0.copy()
        rec.see(ids, dist, t_start, tol)
        handed, handed_ids, handed_t = [], [], []
        empty = P[:0]

        def out(miss, ids_, dist_, reached):
            rec.end(ids_, dist_, reached)
            return (miss, np.vstack([empty] + handed), np.concatenate([ids[:0]] + handed_ids),
                    np.concatenate([t0[:0]] + handed_t))

        for k in range(n_steps):
            before, P = P, self.step(P, h)
            finite = np.all(np.isfinite(P), axis=1)
            if not np.all(finite):
                if self.window is not None:
                    dist = np.linalg.norm(before - self.x_star, axis=1)
                    rec.end(ids, np.where(finite, dist, np.inf), False)
                    return float("inf"), empty, ids[:0], t0[:0]
                P[~finite] = np.inf
            dist = np.linalg.norm(P - self.x_star, axis=1)
            t = t_start + (k + 1) * h
            rec.see(ids, dist, t, tol)
            if handoff > self.settle:  # also a start that stepped over the ball: its
                inside = dist < handoff  # position outside it goes on
                handed.append(before[inside])
                handed_ids.append(ids[inside])
                handed_t.append(t[inside] - h)
            else:
                inside = dist < handoff
                rec.end(ids[inside], dist[inside], True)
            keep = ~inside
            P, dist, ids, t_start = P[keep], dist[keep], ids[keep], t_start[keep]
            if not len(P):
                return out(0.0, ids, dist, True)
            if self.window is not None and k % _CHECK_EVERY == 0 and np.all(dist < tol):
                return out(0.0, ids, dist, True)
            if per is not None and (k + 1) % per == 0:
                stuck = _stuck(P, last[ids], dist, tol, (n_steps - k - 1) / per, every)
                if stuck is not None:
                    rec.end(ids, dist, dist < tol)
                    return stuck, empty, ids[:0], t0[:0]
                last[ids] = P
        reached = dist < tol
        missed = dist[~reached]
        return out(float(missed.max()) if missed.size else 0.0, ids, dist, reached)
