"""The rollout guard of GP-MDS: do rollouts of the reshaped field all reach the attractor?

The guard is :func:`emds_lab.learning.convergence.guard_converges`, the check of a field as
it is run: the integrator ``guard_method`` (explicit Euler by default, as a controller runs
it) at the step ``guard_dt`` (the demonstrations' sampling step, or the plant's control
period), from the demonstrations' starts, 100 seeded random starts in the data's box
(doubled) and the starts round the zeros of ``1 + p + i q`` (:mod:`.zeros`), each required
to come within 1 % of the data's extent of the attractor within 3 times the longest
demonstration's duration.

A start that comes within the identity radius counts as converged: in that ball the field
is the OD's, and SEDS and StableLinearDS decrease ``|x - x*|`` at least like
``exp(-margin t)``, so the ball is invariant. The guard stops, refusing, once every start
still out moved too little over a demonstration duration to arrive.
"""

from __future__ import annotations

import numpy as np

from .._od_base import sampling_step
from ..convergence import ConvergenceReport, guard_converges
from ..seds import SEDS
from ..stable_linear import StableLinearDS
from ._params import is_auto


class RolloutGuard:
    """The rollouts a kept map must pass (mixin of GPMDS)."""

    def _guard_step(self, X: np.ndarray, V: np.ndarray, groups: np.ndarray) -> float | None:
        """The step the guard integrates with: ``guard_dt``, or with "auto" the
        demonstrations' sampling step (None: no groups, nothing known)."""
        if not is_auto(self.guard_dt):
            return float(self.guard_dt)
        return sampling_step(X, V, groups)

    def _guard_report(self, X: np.ndarray, V: np.ndarray,
                      groups: np.ndarray) -> ConvergenceReport | None:
        """The guard's rollouts of the current map (None: no step known)."""
        dt = self._guard_step(X, V, groups)
        if not dt:
            return None
        velocity = self.as_emds().velocity_at_h  # = predict, without its per-call checks
        return guard_converges(lambda P: velocity(P, 1.0), X, groups, dt,
                               attractor=self.od.attractor, method=self.guard_method,
                               extra_starts=self._zero_starts(X),
                               settle_radius=self._frozen_radius())

    def _rollout_miss(self, X: np.ndarray, V: np.ndarray, groups: np.ndarray) -> float:
        """How far from the attractor the rollouts that did not converge end (the largest
        distance; 0 if all converged, inf if one diverged; no groups: 0)."""
        report = self._guard_report(X, V, groups)
        return 0.0 if report is None else report.miss

    def _frozen_radius(self) -> float:
        """The ball within which the guard takes a start as converged: the identity radius
        for SEDS and StableLinearDS (their balls round the attractor are invariant), else
        0 (nothing is taken as converged before the end)."""
        return self.identity_radius_ if isinstance(self.od, (SEDS, StableLinearDS)) else 0.0
