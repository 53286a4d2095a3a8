"""Held-out rollouts of GP-MDS: a reshaping is kept only if it is run no worse than its OD.

A candidate that beats the OD's velocity error on held-out demonstrations (the folds of
:mod:`.hyperparameters`) is also run: built on the other demonstrations, it is integrated
as the guard integrates (``guard_method`` at ``guard_dt``) from each held-out
demonstration's start, and so is the OD. It is kept only if

- the mean DTW distance of its rollouts (over each demonstration's duration) to the
  held-out demonstrations is at most ``_DTW_SLACK`` = 1.05 times the OD's, and
- every rollout comes within 1 % of the data's extent of the attractor within
  ``_ARRIVAL`` = 1.5 times its demonstration's duration (or, where the OD itself takes
  longer, no later than the OD, and at most the guard's 3 durations).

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

_DTW_SLACK = 1.05  # a kept map's held-out DTW is at most this times the OD's
_ARRIVAL = 1.5  # ... and it arrives within this many demonstration durations
_DTW_POINTS = 100  # points (at most, evenly spaced) of each curve the DTW compares


def _thin(P: np.ndarray) -> np.ndarray:
    return P[np.linspace(0, len(P) - 1, min(len(P), _DTW_POINTS)).round().astype(int)]


class HeldOutRollouts:
    """The held-out rollout check of a candidate (mixin of GPMDS)."""

    def _run_held_out(self, field, X, groups, test, h, horizon, tol):
        """``(dtw, arrival)`` per held-out demonstration of the fold ``test`` (a row mask):
        the DTW of the rollout from its start over its duration, and the first time the
        rollout is within ``tol`` of the attractor (inf: not within ``horizon`` times its
        duration)."""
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
        inside = dist < tol
        arrival = np.where(inside.any(axis=0), inside.argmax(axis=0) * h, np.inf)
        dtw = [dtw_distance(_thin(traj[: int(round(T / h)) + 1, j]), _thin(d))
               if np.all(np.isfinite(traj[: int(round(T / h)) + 1, j])) else np.inf
               for j, (d, T) in enumerate(zip(demos, durations))]
        return np.array(dtw), arrival, durations

    def _rollout_verdict(self, hp, X, V, F, Y, valid, groups, folds) -> str | None:
        """None if the candidate ``hp``, built fold by fold, passes the held-out rollout
        check (see :mod:`.acceptance`); else why not."""
        h = self._guard_step(X, V, groups)
        self._demo_dt = sampling_step(X, V, groups)
        if not h or not self._demo_dt:
            return None
        tol = GUARD_TOLERANCE * float(np.max(X.max(axis=0) - X.min(axis=0)))
        od_runs = getattr(self, "_od_held_out", None)
        if od_runs is None:  # the OD's rollouts: the same for every candidate
            od_runs = [self._run_held_out(self.od, X, groups, t, h, GUARD_HORIZON, tol)
                       for t in folds]
            self._od_held_out = od_runs
        dtw, od_dtw, late = [], [], []
        for t, (od_d, od_arr, durations) in zip(folds, od_runs):
            self._build(X[~t], V[~t], F[~t], Y[~t], valid[~t], groups[~t], hp,
                        support="dense")
            velocity = self.as_emds().velocity_at_h
            limit = np.minimum(np.maximum(_ARRIVAL, od_arr / durations),
                               GUARD_HORIZON) * durations
            d, arr, _ = self._run_held_out(lambda P: velocity(P, 1.0), X, groups, t, h,
                                           float(np.max(limit / durations)), tol)
            dtw.extend(d)
            od_dtw.extend(od_d)
            late.extend(arr > limit * (1 + 1e-9))
        ratio = float(np.mean(dtw) / max(np.mean(od_dtw), 1e-300))
        if not ratio <= _DTW_SLACK:
            return (f"held-out rollouts' DTW {ratio:.3g} times the OD's (at most "
                    f"{_DTW_SLACK:g})")
        if any(late):
            return (f"{int(np.sum(late))} of {len(late)} held-out rollouts arrive later than "
                    f"{_ARRIVAL:g} times their demonstration's duration (and than the OD)")
        return None
