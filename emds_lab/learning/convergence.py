"""Whether rollouts of a velocity field reach its attractor: the check every learner shares.

:func:`converges` integrates a batch of starts and reports, per start, whether it reached
the attractor, when, and how close it came. GP-MDS's rollout guard, SEDS's ``converged_``,
the benchmarks' "random starts converge" counts and the tests all call it.
:func:`guard_converges` is the check as a model is run: explicit Euler at the
demonstrations' sampling step (or a controller's period), from the demonstrations' starts
and seeded random starts in the data's box doubled, each required to reach the attractor
within 3 times the longest demonstration's duration.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

__all__ = ["ConvergenceReport", "converges", "guard_converges", "guard_starts"]

METHODS = ("rk4", "euler")
GUARD_STARTS = 100  # seeded random starts of :func:`guard_converges`
GUARD_HORIZON = 3.0  # its horizon, in longest demonstration durations
GUARD_TOLERANCE = 0.01  # its tolerance, as a fraction of the data's extent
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
    method: str = "euler",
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
        Integration step: the step the field will be run with (the demonstrations'
        sampling step, or a controller's period).
    attractor : array, shape (d,)
    tolerance : float
        A start converged if it ends within this distance of the attractor.
    max_time, max_steps : float or int
        Horizon: ``ceil(max_time / step)`` steps, or ``max_steps`` steps of ``dt``
        (exactly one of the two).
    method : {"euler", "rk4"}
        Explicit Euler (how a controller runs a field: one evaluation per period) or
        classical Runge-Kutta.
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


def step(f: Callable[[np.ndarray], np.ndarray], P: np.ndarray, h: float,
         method: str = "euler") -> np.ndarray:
    """One step h of ``method`` ("euler" or "rk4") of the field f from positions P (n, d)."""
    k1 = f(P)
    if method == "euler":
        return P + h * k1
    k2 = f(P + 0.5 * h * k1)
    k3 = f(P + 0.5 * h * k2)
    k4 = f(P + h * k3)
    return P + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def guard_starts(X: np.ndarray, groups: np.ndarray, n_random: int = GUARD_STARTS,
                 seed: int = 0) -> np.ndarray:
    """The starts of :func:`guard_converges`, shape (n_demos + n_random, d): each
    demonstration's first point, then ``n_random`` uniform in the box of X doubled about
    its centre (``numpy.random.default_rng(seed)``)."""
    lo, hi = X.min(axis=0), X.max(axis=0)
    rng = np.random.default_rng(seed)
    box = 0.5 * (lo + hi) + rng.uniform(-1, 1, (int(n_random), X.shape[1])) * (hi - lo)
    firsts = [np.flatnonzero(groups == g)[0] for g in dict.fromkeys(groups.tolist())]
    return np.vstack([X[firsts], box])


def guard_converges(
    field: Any,
    X: np.ndarray,
    groups: np.ndarray,
    dt: float,
    *,
    attractor: np.ndarray,
    method: str = "euler",
    extra_starts: np.ndarray | None = None,
    settle_radius: float = 0.0,
    n_random: int | None = None,
    seed: int = 0,
) -> ConvergenceReport:
    """Whether a field reaches its attractor when run as a controller runs it.

    Every start of :func:`guard_starts` (and ``extra_starts``) is integrated at step dt
    (explicit Euler by default) for ``GUARD_HORIZON`` = 3 times the longest demonstration's
    duration and must end within ``GUARD_TOLERANCE`` = 1 % of the data's extent (the
    largest side of the box of X) of the attractor, or within ``settle_radius``. The
    integration stops once every start is in, or once every start still out moves too
    little, over a demonstration's duration, to arrive in the time left.

    Parameters
    ----------
    field : callable or estimator
        As for :func:`converges`.
    X : array, shape (n, d)
        Stacked demonstration positions (rows of one demonstration consecutive).
    groups : array, shape (n,)
        Demonstration id per row.
    dt : float
        The step the field is run with: the demonstrations' sampling step, or the
        controller's period.
    attractor : array, shape (d,)
    method : {"euler", "rk4"}
    extra_starts : array, shape (m, d), optional
        More starts (e.g. round the places a learned map could trap rollouts).
    settle_radius : float
        See :func:`converges` (a ball round the attractor known to be invariant).
    n_random, seed : int
        Number (None: ``GUARD_STARTS`` = 100) and seed of the random starts.

    Returns
    -------
    ConvergenceReport
        One row per start, in the order of :func:`guard_starts` then ``extra_starts``.
    """
    X = np.asarray(X, dtype=float)
    groups = np.asarray(groups)
    starts = guard_starts(X, groups, GUARD_STARTS if n_random is None else n_random, seed)
    if extra_starts is not None and len(extra_starts):
        starts = np.vstack([starts, extra_starts])
    duration = dt * max(int(np.sum(groups == g)) - 1 for g in dict.fromkeys(groups.tolist()))
    extent = float(np.max(X.max(axis=0) - X.min(axis=0)))
    return converges(field, starts, dt, attractor=attractor, tolerance=GUARD_TOLERANCE * extent,
                     max_time=GUARD_HORIZON * max(duration, dt), method=method,
                     settle_radius=settle_radius, stop_early=max(duration, dt))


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
        return step(self.field, P, h, self.method)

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
