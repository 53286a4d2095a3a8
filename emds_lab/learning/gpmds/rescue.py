"""The rescue policy of GP-MDS: what is tried, in order, before a map is refused.

A candidate whose held-out rollouts pass (:mod:`.acceptance`) is kept only if it passes the
guards: a lower training velocity error than the OD's, rollouts from the training
demonstrations' starts with a DTW within 1.05 times the OD's,
and every rollout of the guard (:mod:`.guard`) reaching the attractor. It is put through
them as fitted, or cut first if its ``1 + p + i q`` has zeros (:mod:`.zeros`); then the
rescues of :data:`RESCUES` are applied in order until one version passes:

1. ``cut``: a 2-D map with zeros outside the identity ball is scaled down near the curve
   that joins them (``cut_width`` > 0), before any guard: no map with a zero is kept at
   full strength.
2. ``identity_ball`` (``identity_radius="auto"``): rollouts that circle the attractor get
   a larger identity ball, the next radius r of ``_IDENTITY_LADDER`` with 1.5 r (halfway
   through the blend from r to 2 r) beyond the farthest of them.
3. ``shrink``: the whole map toward the OD, ``M = I + a (M_GP - I)`` with a
   ``_ZERO_MARGIN`` times the largest factor that leaves no zero: no zero, no sink beside
   one and no cycle round one. Outside the identity blend and the kappa clamp the field is
   affine in a, so a map that beat the OD held out at full strength still does.

The fitted model records which rescue made its map pass (``rescue_``, also in
``validation_["rescue"]``; None: passed as fitted, or no map kept). If none passes, the
model keeps no support point (M = I, the OD itself).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator

import numpy as np

from ..metrics import relative_velocity_error
from ._params import DTW_SLACK, IDENTITY_FRACTION, is_auto

log = logging.getLogger(__package__)

# identity radii (units of L) tried in turn while rollouts from random starts do not all
# converge (identity_radius="auto"): a cycle round the attractor lies inside a larger ball
_IDENTITY_LADDER = (IDENTITY_FRACTION, 0.1, 0.2, 0.4)
_GUARD_TRIES = 2  # candidates (best held-out error first) put through the guards
_ROLLOUT_TRIES = 4  # candidates (best held-out error first) whose held-out rollouts are run
_ZERO_MARGIN = 0.9  # a refused map is shrunk to this fraction of its zero-free scale


@dataclass
class Trial:
    """One candidate map on its way through the guards and rescues.

    ``factor`` starts as ``_ZERO_MARGIN`` times the map's zero-free scale and becomes the
    cut's floor once cut; ``miss`` is the last guard's verdict (0 passed, > 0 the farthest
    rollout that did not converge, None the training error was not below the OD's).
    """

    model: Any
    X: np.ndarray
    V: np.ndarray
    groups: np.ndarray
    index: int
    od_error: float
    first_radius: float
    factor: float
    reasons: list[str]
    label: str = ""
    cut: bool = False
    scale: float = 1.0
    miss: float | None = field(default=None)  # None also: training rollouts worse

    @property
    def needs_cut(self) -> bool:
        return self.factor < _ZERO_MARGIN and self.model.cut_width > 0

    def passes(self, where: str) -> bool:
        """Put the model's current map through the guards; record why it failed."""
        m = self.model
        err = relative_velocity_error(m.predict, self.X, self.V)
        if not err < self.od_error:
            self.reasons.append(f"{where}: training error {err:.4g} >= the OD's "
                                f"{self.od_error:.4g}")
            self.miss = None
            return False
        ratio = m._training_dtw_ratio(self.X, self.V, self.groups)
        if not ratio <= DTW_SLACK:
            self.reasons.append(f"{where}: rollouts from the training starts have a DTW "
                                f"{ratio:.3g} times the OD's (at most {DTW_SLACK:g})")
            self.miss = None
            return False
        self.miss = m._rollout_miss(self.X, self.V, self.groups)
        if self.miss:
            self.reasons.append(f"{where}: rollouts from random starts did not all converge "
                                f"(the farthest ended {self.miss:.4g} from the attractor)")
            log.info("GP-MDS: %s", self.reasons[-1])
        return self.miss == 0.0


@dataclass(frozen=True)
class Rescue:
    """A named step of the policy: ``attempts(trial)`` changes the map and yields the label
    of each version to put through the guards."""

    name: str | None
    attempts: Callable[[Trial], Iterator[str]]


def _as_fitted(t: Trial) -> Iterator[str]:
    if not t.needs_cut:
        yield f"{t.label}, identity radius {t.first_radius:.4g}"


def _cut(t: Trial) -> Iterator[str]:
    if t.needs_cut:
        t.factor = t.model._cut(t.X, t.factor)
        t.cut = True
        t.label += f", cut to {t.factor:.3g} within {float(t.model.cut_width):g} length scales"
        yield f"{t.label}, identity radius {t.first_radius:.4g}"


def _identity_ball(t: Trial) -> Iterator[str]:
    m, radius = t.model, t.first_radius
    ladder = [f * m.data_length_scale_ for f in _IDENTITY_LADDER] \
        if is_auto(m.identity_radius) else []
    while t.miss:  # None: a larger ball only brings the field closer to the OD's
        # the blend (r to 2 r) must pass the farthest end by halfway: a cycle that far out
        # is broken; one round the whole shape is not, and is not tried
        radius = next((r for r in ladder if r > radius and 1.5 * r >= t.miss), None)
        if radius is None:
            return
        m.identity_radius_ = radius
        yield f"{t.label}, identity radius {radius:.4g}"


def _shrink(t: Trial) -> Iterator[str]:
    m = t.model
    m.identity_radius_ = t.first_radius
    if t.cut:
        m._set_cut(np.empty((0, 2)), 1.0, 1.0)
        t.cut = False
    if t.factor < _ZERO_MARGIN:
        m._shrink(t.factor)
        t.scale = t.factor
        yield f"candidate {t.index}, shrunk to {t.factor:.3g}"


AS_FITTED = Rescue(None, _as_fitted)
#: the rescues, in the order they are applied to a map that has not passed
RESCUES = (Rescue("cut", _cut), Rescue("identity_ball", _identity_ball),
           Rescue("shrink", _shrink))
RESCUE_NAMES = tuple(r.name for r in RESCUES)


def fit_first_accepted(model, ranked, hp_ml, X, V, F, Y, valid, groups,
                       verdict: Callable[[tuple], str | None] | None = None) -> None:
    """Build ``model`` with the first candidate of ``ranked`` ((index, hp) pairs, best
    held-out error first) that passes ``verdict`` (the held-out rollouts of
    :mod:`.acceptance`: None, else why not; at most ``_ROLLOUT_TRIES`` candidates asked)
    and then the guards as fitted or after a rescue (at most ``_GUARD_TRIES``); none
    passes: no support point (with the best candidate's, else ``hp_ml``'s,
    hyper-parameters)."""
    reasons: list[str] = list(model.validation_.pop("rejected", []))
    first_radius = model.identity_radius_
    model.rescue_ = None
    asked = guarded = 0
    for index, hp in ranked:
        if guarded >= _GUARD_TRIES or asked >= _ROLLOUT_TRIES:
            break
        if verdict is not None:
            asked += 1
            why = verdict(hp)
            if why is not None:
                reasons.append(f"candidate {index}: {why}")
                log.info("GP-MDS: %s", reasons[-1])
                continue
        guarded += 1
        model.length_scale_, model.signal_std_, model.noise_std_ = hp
        model._build(X, V, F, Y, valid, groups, hp)
        if not (model.validate and model.n_support_):
            model.validation_["chosen"] = index if model.validate else None
            return
        od_error = relative_velocity_error(model.od, X, V)
        model.identity_radius_ = first_radius
        trial = Trial(model, X, V, groups, index, od_error, first_radius,
                      _ZERO_MARGIN * model._zero_free_scale(X), reasons, f"candidate {index}")
        for rescue in (AS_FITTED, *RESCUES):
            for where in rescue.attempts(trial):
                if trial.passes(where):
                    return _accept(trial, rescue.name)
    model.identity_radius_ = first_radius
    hp = ranked[0][1] if ranked else hp_ml
    model.length_scale_, model.signal_std_, model.noise_std_ = hp
    model._build(X, V, F, Y, valid, groups, hp, max_support=0)
    model.validation_["chosen"] = "od"
    if reasons:
        model.validation_["rejected"] = reasons
    log.info("GP-MDS: no candidate accepted: no reshaping (the OD itself)")


def _accept(t: Trial, rescue: str | None) -> None:
    m = t.model
    if t.cut:
        m.validation_["cut"] = {"floor": t.factor, "width": float(m.cut_width),
                                "n_points": len(m.cut_points_)}
    m.validation_.update(chosen=t.index, identity_radius=m.identity_radius_,
                         output_scale=t.scale, rescue=rescue)
    m.rescue_ = rescue
    if t.reasons:
        m.validation_["rejected"] = t.reasons
