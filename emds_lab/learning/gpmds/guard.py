"""The rollout guard of GP-MDS: do rollouts of the reshaped field all reach the attractor?

Rollouts start at the demonstrations' starts, at ``_GUARD_STARTS`` seeded random starts in
the data's box (doubled) and round the zeros of ``1 + p + i q`` (:mod:`.zeros`), and run
10 times the longest demonstration's duration; one converged if it ends within 1 % of the
data's extent from the attractor (:func:`emds_lab.learning.convergence.converges`, RK4).

A start that comes within the identity radius counts as converged: in that ball the field
is the OD's, and SEDS and StableLinearDS decrease ``|x - x*|`` at least like
``exp(-margin t)``, so the ball is invariant. Steps are ``duration / _GUARD_STEPS`` (at
least the demonstrations' step dt) until a start comes within ``_HANDOFF`` identity radii,
the blend's outer edge; from there it goes on at dt, so no trap near the attractor is
stepped over (``tests/learning/test_gpmds_shrink.py``). The guard stops, refusing, once
every start still out moved too little over a demonstration duration to arrive.
"""

from __future__ import annotations

import numpy as np

from .._od_base import sampling_step
from ..convergence import converges
from ..seds import SEDS
from ..stable_linear import StableLinearDS

_GUARD_STARTS = 100  # random starts of the rollout guard
_GUARD_STEPS = 50.0  # the guard's RK4 steps per demonstration duration (at most one per sample)
_HANDOFF = 2.0  # ... outside this many identity radii; inside, one per sample (1: never)


class RolloutGuard:
    """The rollouts a kept map must pass (mixin of GPMDS)."""

    def _rollout_miss(self, X: np.ndarray, V: np.ndarray, groups: np.ndarray) -> float:
        """How far from the attractor the rollouts that did not converge end (the largest
        distance; 0 if all converged, inf if one diverged; no groups: 0)."""
        dt = sampling_step(X, V, groups)
        if not dt:
            return 0.0
        ids = list(dict.fromkeys(groups.tolist()))
        duration = dt * max(int(np.sum(groups == g)) for g in ids)
        lo, hi = X.min(axis=0), X.max(axis=0)
        extent = float(np.max(hi - lo))
        rng = np.random.default_rng(0)
        box = 0.5 * (lo + hi) + rng.uniform(-1, 1, (_GUARD_STARTS, X.shape[1])) * (hi - lo)
        starts = np.vstack([X[[np.flatnonzero(groups == g)[0] for g in ids]], box,
                            self._zero_starts(X)])
        velocity = self.as_emds().velocity_at_h  # = predict, without its per-call checks
        frozen = self._frozen_radius()
        return converges(lambda P: velocity(P, 1.0), starts, dt, attractor=self.od.attractor,
                         tolerance=0.01 * extent, max_time=10 * duration, method="rk4",
                         coarse_step=max(dt, duration / _GUARD_STEPS),
                         handoff_radius=_HANDOFF * frozen, settle_radius=frozen,
                         stop_early=duration).miss

    def _frozen_radius(self) -> float:
        """The ball within which the guard takes a start as converged: the identity radius
        for SEDS and StableLinearDS (their balls round the attractor are invariant), else
        0 (nothing is taken as converged before the end)."""
        return self.identity_radius_ if isinstance(self.od, (SEDS, StableLinearDS)) else 0.0
