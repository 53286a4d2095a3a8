"""Held-out rollouts of GP-MDS: a reshaping is kept only if it is run no worse than its OD.

A candidate that beats the OD's velocity error on held-out demonstrations (the folds of
:mod:`.hyperparameters`) is also run: built on the other demonstrations, it is integrated
as the guard integrates (``guard_method`` at ``guard_dt``; a 2-D map with zeros cut first,
as the fit cuts it) from each held-out demonstration's start, and so is the OD fitted on all
the demonstrations (which has seen the held-out ones: a conservative reference, where the
velocity errors compare each fold's own OD). It is kept only if

- the mean DTW distance of its rollouts (over each demonstration's duration) to the
  held-out demonstrations is at most ``DTW_SLACK`` = 1.05 times the OD's, and
- every rollout comes within the identity ball (where the field is the OD's; at least 1 %
  of the data's extent, and at least as far as its demonstration ends) of the attractor
  within
  ``_ARRIVAL`` = 1.5 times the demonstrations' duration (the longest; where the OD itself
  takes longer, no later than the OD, and at most the guard's 3 durations).

Otherwise the next candidate is tried; why each was refused is recorded
(``validation_["rejected"]``). A lower velocity error alone can come with rollouts that
arrive late or stray from the demonstrations (a map that slows the field where the
demonstrations were slow, and turns it where they turned, but lets a rollout fall behind
and leave the demonstrated path).
"""

from __future__ import annotations

import numpy as np

from .._od_base import sampling_step
from ..convergence import GUARD_HORIZON, GUARD_TOLERANCE, step
from ..metrics import dtw_distance
from ._params import DTW_SLACK
from .rescue import _ZERO_MARGIN

_ARRIVAL = 1.5  # ... and it arrives within this many demonstration durations
_DTW_POINTS = 100  # points (at most, evenly spaced) of each curve the DTW compares


def _thin(P: np.ndarray) -> np.ndarray:
    return P[np.linspace(0, len(P) - 1, min(len(P), _DTW_POINTS)).round().astype(int)]


class HeldOutRollouts:
    """The held-out rollout check of a candidate (mixin of GPMDS)."""

    def _run_held_out(self, field, X, groups, test, h, horizon, tol):
        """``(dtw, arrival, duration)`` per held-out demonstration of the fold ``test`` (a
        row mask): the DTW of the rollout from its start over its duration, and the first
        time the rollout is within ``tol`` of the attractor, or as close as the
        demonstration ends (inf: not within ``horizon`` times the longest duration)."""
        ids = list(dict.fromkeys(groups[test].tolist()))
        demos = [X[groups == g] for g in ids]
        durations = np.array([self._demo_dt * (len(d) - 1) for d in demos])
        n = int(np.ceil(horizon * durations.max() / h))
        P = np.array([d[0] for d in demos])
        traj = np.empty((n + 1, len(demos), X.shape[1]))
        traj[0] = P
        x_star = np.asarray(self.od.attractor, dtype=float)
        for k in range(n):
            P = step(field, P, h, self.guard_method)
            traj[k + 1] = P
            if not np.all(np.isfinite(P)):
                traj[k + 1:] = np.inf
                break
        dist = np.linalg.norm(traj - x_star, axis=2)
        # arrived: as close as the demonstration's own end, at least within tol
        ends = np.array([np.linalg.norm(d[-1] - x_star) for d in demos])
        inside = dist < np.maximum(tol, ends)
        arrival = np.where(inside.any(axis=0), inside.argmax(axis=0) * h, np.inf)
        dtw = [dtw_distance(_thin(traj[: int(round(T / h)) + 1, j]), _thin(d))
               if np.all(np.isfinite(traj[: int(round(T / h)) + 1, j])) else np.inf
               for j, (d, T) in enumerate(zip(demos, durations))]
        return np.array(dtw), arrival, durations

    def _training_dtw_ratio(self, X: np.ndarray, V: np.ndarray, groups: np.ndarray) -> float:
        """The mean DTW of the current map's rollouts from the training demonstrations'
        starts (over their durations, integrated as the guard integrates) over the OD's
        (1.0 when no step is known)."""
        h = self._guard_step(X, V, groups)
        self._demo_dt = sampling_step(X, V, groups)
        if not h or not self._demo_dt:
            return 1.0
        every = np.ones(len(X), bool)
        velocity = self.as_emds().velocity_at_h
        od = self._run_held_out(self.od, X, groups, every, h, 1.0, 0.0)[0]
        gp = self._run_held_out(lambda P: velocity(P, 1.0), X, groups, every, h, 1.0, 0.0)[0]
        return float(np.mean(gp) / max(np.mean(od), 1e-300))

    def _cut_as_fitted(self, X: np.ndarray) -> None:
        """Cut the current map near its zeros as the fit cuts it before the guards (2-D
        complex form with ``cut_width`` > 0 and zeros on the grid over X; see :mod:`.zeros`)."""
        factor = _ZERO_MARGIN * self._zero_free_scale(X)
        if factor < _ZERO_MARGIN and self.cut_width > 0:
            self._cut(X, factor)

    def _rollout_verdict(self, hp, X, V, groups) -> str | None:
        """None if the candidate ``hp``, built fold by fold (the folds of the validation,
        each on its OD), passes the held-out rollout check (see :mod:`.acceptance`); else
        why not."""
        h = self._guard_step(X, V, groups)
        self._demo_dt = sampling_step(X, V, groups)
        if not h or not self._demo_dt:
            return None
        # arrived: within the identity ball (where the field is the OD's) or 1 % of the extent
        tol = max(GUARD_TOLERANCE * float(np.max(X.max(axis=0) - X.min(axis=0))),
                  self.identity_radius_)
        od_runs = getattr(self, "_od_held_out", None)
        if od_runs is None:  # the OD's rollouts: the same for every candidate
            od_runs = [self._run_held_out(self.od, X, groups, f.test, h, GUARD_HORIZON, tol)
                       for f in self._folds]
            self._od_held_out = od_runs
        dtw, od_dtw, late = [], [], []
        self.length_scale_ = hp[0]  # the cut's width is in its length scales
        longest = self._demo_dt * max(int(np.sum(groups == g)) - 1
                                      for g in set(groups.tolist()))
        for f, (od_d, od_arr, durations) in zip(self._folds, od_runs):
            limit = np.minimum(np.maximum(_ARRIVAL * longest, od_arr), GUARD_HORIZON * longest)
            with self._using_od(f.od):
                self._build(X[~f.test], V[~f.test], f.F, f.Y, f.valid, groups[~f.test], hp,
                            support="dense")
                self._cut_as_fitted(X[~f.test])
                velocity = self.as_emds().velocity_at_h
                d, arr, _ = self._run_held_out(lambda P: velocity(P, 1.0), X, groups, f.test,
                                               h, float(np.max(limit) / np.max(durations)), tol)
            self._set_cut(np.empty((0, X.shape[1])), 1.0, 1.0)
            dtw.extend(d)
            od_dtw.extend(od_d)
            late.extend(arr > limit * (1 + 1e-9))
        ratio = float(np.mean(dtw) / max(np.mean(od_dtw), 1e-300))
        if not ratio <= DTW_SLACK:
            return (f"held-out rollouts' DTW {ratio:.3g} times the OD's (at most "
                    f"{DTW_SLACK:g})")
        if any(late):
            return (f"{int(np.sum(late))} of {len(late)} held-out rollouts arrive later than "
                    f"{_ARRIVAL:g} times the demonstrations' duration (and than the OD)")
        return None
