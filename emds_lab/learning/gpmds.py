"""GP-MDS: the LMDS reshaping learned from demonstrations (Kronander et al., 2015).

A :class:`GPMDS` is a reshaping map (``dim``, ``rotation(X)``, ``speed(X)``) built on a
given, fitted original dynamics f. It plugs into :class:`emds_lab.ds.Modulation` exactly
where the programmed map does; the Modulation clamps kappa to ``[kappa_min, kappa_max]``
(kappa_min > -1), so ``det M = (1 + h kappa)^d > 0``: M stays full rank.

Learning: for each demonstration point the targets of :mod:`.targets` are regressed by
independent zero-mean GPs with a squared-exponential kernel sharing the support set and
the hyper-parameters, so one Cholesky factor serves them all. In 3-D the outputs are the
rotation vector and kappa (clamped to the Modulation's range). In 2-D (``target_form=
"complex"``, the default) they are ``(p, q)`` with ``1 + p + i q = (1 + kappa) e^{i phi}``,
i.e. ``M = I + [[p, -q], [q, p]]``: the same family ``(1 + kappa) R(phi)``, with
``phi = atan2(q, 1 + p)`` and ``kappa = |1 + p + i q| - 1`` read back (then clamped). No
angle is unwrapped, so noisy slow points at a demonstration's ends cannot put whole
stretches a full turn (2 pi) away from their neighbours: on the handwriting loop the
unwrapped angle targets spanned -9.6 to 10.8 rad and the ``"angle"`` form (GPs on
the unwrapped angle and kappa, as in Kronander et al.; 2-D targets unwrapped consistently
across demonstrations) made the held-out error worse for every hyper-parameter tried.
At h < 1 the rotation is ``h phi`` with phi in (-pi, pi]: continuous except where the
demonstrations reverse the OD (|phi| near pi). Where ``1 + p + i q`` passes through 0
phi is undefined (kappa clamped to kappa_min): around such a point phi can wind by 2 pi,
which lets the field follow a self-crossing loop but also lets trajectories circulate
forever; the rollout guard below rejects such maps (it does so on the benchmark's loop).

Hyper-parameters (``"auto"``, the default): the length scale, signal and noise std
maximise the GP marginal likelihood of the targets (scikit-learn's optimiser, on at most
200 points, length scale bounded to [0.02, 3] data length scales L, L the RMS distance of
the demonstrations to the attractor). With ``validate=True`` and at least two
demonstrations, that choice and a grid (length scales 0.05, 0.1, 0.2 and 0.3 L times noise
stds 0.3, 1 and 3 signal stds, the signal std of the marginal likelihood) are compared by
leave-demonstrations-out velocity error (at most 3 folds) against the OD alone; only
candidates that beat the OD on held-out demonstrations are kept, best first. The best
one is then built on all the data and accepted only if it is
better than the OD on its own training data and RK4 rollouts from the demonstrations'
starts and 100 seeded random starts in the data's box (doubled) all reach the attractor
(within 1 % of the data's extent, after 10 times the longest demonstration). In the 2-D
complex form the rollouts also start round every zero of ``1 + p + i q`` of index +1
outside the identity ball (found on a grid over the data's box, doubled, as a cell round
which its argument turns by 2 pi): there the rotation is undefined and kappa clamped, the
field's direction turns once round the point and can make it a sink (LASA's Snake: 6 of
1,000 random starts stopped beside one, in a basin the guard's 100 random starts missed).
Before refusing (``identity_radius="auto"``) the identity ball is grown to 10, 20 or 40 %
of L, the first r with 1.5 r (halfway through the blend from r to 2 r) beyond the farthest
rollout that did not converge, while the training error stays below the OD's: on LASA's S
shape every map let rollouts circle the attractor 0.26 L away and was refused with the 5 %
ball; 20 % keeps it and cuts the held-out velocity error by 44 %. A 2-D map whose
``1 + p + i q`` has zeros outside the identity ball is cut before the guard sees it
(``cut_width`` > 0, the default), so no map is kept at full strength with a zero, where
the rotation is undefined and the field's direction jumps: a zero is
where p = -1 and q = 0, and the zeros are joined, to each other or to the identity ball, by
segments of the curve q = 0 along which p < -1. Scaled down near those segments only,
``M = I + a(x) (M_GP - I)`` with ``a = a0`` on them (a0 below), rising to 1 within about
``cut_width`` length scales, ``1 + a (p + i q)`` has no zero (where q = 0 and p < -1,
a p > -1: a0 is 0.9 / max(-p) over the grid's crossings; elsewhere q != 0 or p >= -1).
On development draws 200-209 of the benchmark's loop
the cut map passed the guard on 10 of 10 with a width of 1 length scale (0.5: 4; 2: 9 of 9)
and cut SEDS's held-out error by 33-51 %. Cutting before the first guard, not after a
refusal at full strength, spares the refused guard, which ran the whole horizon because
starts circled instead of stopping (the loop's GP-MDS fit on seed 0: 1.33 -> 0.67 s of CPU,
the same map). On the development draws 200-209 of corners and
the S-curve, 6 of the 39 maps kept at full strength (on SEDS and on the linear OD) had
zeros (``tests/learning/test_gpmds_shrink.py``: one of them); they are now cut. A map
the guard refuses (cut, or with zeros at full strength when ``cut_width=0``) is shrunk
toward the OD as a whole, ``M = I + a (M_GP - I)`` (the targets times a), with a 0.9
times the largest factor at which ``1 + a (p + i q)`` has no zero on the grid
(:meth:`_zero_free_scale`), and put through the guard once more: with
no zero there is no sink beside one and no cycle round one. Outside the identity blend and
the kappa clamp the field is affine in a, so the held-out error is convex in it and a map
that beat the OD held out at full strength still does. The benchmark's loop is the case:
a map that follows the self-crossing must turn the field once round a point inside the
loop, and there it traps starts; on development draws 200-209 every full-strength map was
refused, and shrunk (a = 0.14-0.21) all 10 were kept, cutting SEDS's held-out error by
9-16 % with DTW 0.74-0.99 times SEDS's (the cut: 33-51 %). Otherwise the model keeps no
support point (M = I, the OD itself). So GP-MDS is never worse than its OD on the data it
could check. The choice, the factor (``output_scale``, 1 at full strength or cut), the
cut (``cut``: floor, width, points) and any rejection are in ``validation_``.
:meth:`partial_fit` adds points to a shrunk map at full strength, and keeps a cut as it
is (its points are not recomputed).

Support (``support``): ``"dense"`` (the default) puts every 2nd valid demonstration point
in the support set (one Cholesky factorisation; at most ``max_support``, default 1,000, of
them, evenly spaced); the
noise std then decides how closely the map follows single points. ``"sparse"`` is the
greedy selection of Kronander et al.: points are visited in demonstration order and one
joins the support set only if the current model mispredicts it: relative speed error
``|kappa_pred - kappa| / (1 + kappa)`` above ``speed_threshold``, or angle error above
``angle_threshold`` rad (2-D: the angle between the predicted and the target
``1 + p + i q``; angle form: difference of the unwrapped angles; 3-D: angle between the
predicted and the demonstrated direction). A sparse map corrects the OD only where it is
wrong by more than the thresholds (30 %, 17 degrees by default), more than the 13 % and 6
degrees by which the benchmark's demonstrations differ from each other: on its development
draws 200-209 (``learning_draws`` in ``docs/findings.md``) the dense support cut
SEDS's held-out error by a median 24 % (corners) and 29 % (S-curve) against 23 % and 25 %,
with the slowest fit 1.1 s against 1.6 s (S-curve, with SEDS). On the loop it follows the
self-crossing more closely and the rollout guard refused it on all 10 draws (the sparse map
was kept on 3). :meth:`partial_fit` always selects sparsely.

Units: the length scale is chosen in units of L and ``min_speed="auto"`` is 1 % of the
RMS demonstrated speed; the targets are unit-free. The same motion in mm or m (s or ms)
gives the same field up to the scale.

Local stability: :meth:`modulation` and :meth:`as_emds` use ``identity_radius_``
(``"auto"``: 5 % of L, or the larger ball the rollout guard chose; ``validation_``
records it): M = I within that distance of the attractor (blending to the full
modulation at twice it), so the Jacobian at the attractor is the OD's and the attractor
stays locally asymptotically stable for any signal.

Incremental: :meth:`partial_fit` adds new demonstrations to a fitted model. Only the
new points are considered, each accepted point extends the Cholesky factor by one row
(O(n^2)); nothing is refitted and no hyper-parameter is re-optimised. In 2-D, each new
demonstration's unwrapped angles are shifted by the multiple of 2 pi nearest the median
difference to the model's prediction along it, so a new demonstration cannot contradict
the model by a full turn.

Locally active: a zero-mean GP returns to 0 far from its support points, so M -> I
there. This is asymptotic: ``|output(x)| <= signal_std^2 sum_i |alpha_i|
exp(-r_i^2 / (2 length_scale^2))`` (see :meth:`influence_bound`), so the modulation
decays like a Gaussian of the distance to the data.
"""

from __future__ import annotations

import cmath
import logging
import warnings
from typing import Any

import numpy as np
from scipy.spatial import cKDTree
from sklearn.base import BaseEstimator
from sklearn.exceptions import ConvergenceWarning, NotFittedError
from threadpoolctl import threadpool_limits

from emds_lab.ds import EMDS, Modulation, rodrigues

from ._od_base import LearnedOD, check_points, check_xy, sampling_step, standardise
from .artifacts import ArtifactError, check_param
from .gp import IncrementalGP
from .metrics import relative_velocity_error
from .seds import SEDS
from .stable_linear import StableLinearDS
from .targets import reshaping_targets

log = logging.getLogger(__name__)

__all__ = ["GPMDS"]

AUTO = "auto"
_ML_POINTS = 200
_IDENTITY_FRACTION = 0.05
# identity radii (units of L) tried in turn while rollouts from random starts do not all
# converge (identity_radius="auto"): a cycle round the attractor lies inside a larger ball
_IDENTITY_LADDER = (_IDENTITY_FRACTION, 0.1, 0.2, 0.4)
_MIN_SPEED_FRACTION = 0.01
_GRID = (0.05, 0.1, 0.2, 0.3)  # validated length scales, in units of L
_NOISE_RATIOS = (0.3, 1.0, 3.0)  # validated noise stds, in units of the signal std
_DENSE_STRIDE = 2  # the dense support: every 2nd valid point ...
_DENSE_MAX = 1000  # ... at most this many, evenly spaced (one Cholesky: O(n^3 / 3))
_VERIFY = 3  # support="sparse": best-scored candidates (at most) built sparse on the folds
_GUARD_STARTS = 100  # random starts of the rollout guard
_ZERO_GRID = 120  # grid points per axis of the search for zeros of 1 + p + i q
_ZERO_MAX = 50  # zeros whose surroundings the rollout guard starts from
_GUARD_TRIES = 1  # candidates (best held-out error first) put through the guards
_ZERO_MARGIN = 0.9  # a refused map is shrunk to this fraction of its zero-free scale
_CUT_LOWERINGS = 4  # halvings of a cut's floor while the grid still sees a zero
# query points x cut points up to which the cut's distances are computed directly: a KD-tree
# query costs 0.1-0.15 ms up to 30 points, the direct distances about 0.045 ms plus 0.075 ms
# per 1,000 pairs (measured on the development machine; the same distances to the last bit)
_CUT_DIRECT = 1000
_GUARD_STEPS = 50.0  # the guard's RK4 steps per demonstration duration (at most one per sample)
_HANDOFF = 2.0  # ... outside this many identity radii; inside, one per sample (1: never)


def _is_auto(v: Any) -> bool:
    return isinstance(v, str) and v == AUTO


def _positive(name: str, v: Any, allow_zero: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not np.isfinite(v) \
            or not (v >= 0 if allow_zero else v > 0):
        raise ValueError(f"{name} must be {'>= 0' if allow_zero else 'positive'} or 'auto', "
                         f"got {v!r}")
    return float(v)


def check_od(od: Any, where: str = "GPMDS") -> Any:
    """A fitted original dynamics (``dim``, ``attractor``, callable) or a clear error."""
    if od is None:
        raise ValueError(f"{where}: od is None; pass a fitted original dynamics "
                         "(e.g. SEDS().fit(X, y)) as od")
    if isinstance(od, LearnedOD) and not hasattr(od, "attractor_"):
        raise NotFittedError(f"{where}: the original dynamics {type(od).__name__} is not fitted; "
                             "fit it first (GP-MDS reshapes a given, fitted OD)")
    if not (callable(od) and hasattr(od, "dim") and hasattr(od, "attractor")):
        raise ValueError(f"{where}: od {type(od).__name__} is not an original dynamics (needs "
                         "dim, attractor and od(X) -> (n, d) velocities)")
    return od


class GPMDS(BaseEstimator):
    """Learned reshaping map (GP-MDS) on top of a fitted original dynamics.

    scikit-learn estimator: ``fit(X, y, groups=None)`` with positions X (n, d) and
    velocities y (n, d); ``predict(X)`` gives the reshaped velocities (LMDS, h = 1).

    Parameters
    ----------
    od : OriginalDynamics
        f(x), shape (n, d) -> (n, d), d = 2 or 3, already fitted (it is not refitted).
    length_scale, signal_std, noise_std : float or "auto"
        Squared-exponential kernel hyper-parameters (shared by all outputs); length scale
        in the units of X. "auto": by marginal likelihood (see the module docstring).
    speed_threshold : float
        ``support="sparse"``: relative speed error above which a point joins the model.
    angle_threshold : float
        ``support="sparse"``: angle error (rad) above which a point joins the model.
    min_speed : float or "auto"
        Points with ``|f(x)|`` or ``|xdot|`` below this are skipped (no direction);
        "auto": 1 % of the RMS demonstrated speed.
    kappa_min, kappa_max : float
        Clamp of kappa, applied to the targets and by the Modulation.
    max_support : int, optional
        Stop adding points once the support set has this size.
    relative_to_attractor : bool
        Learn on ``x - od.attractor``: the learned reshaping then moves with the attractor.
    identity_radius : float or "auto"
        M = I within this distance of the attractor (see the module docstring).
    validate : bool
        Check the hyper-parameters on held-out demonstrations (never worse than the OD).
    target_form : {"complex", "angle"}
        2-D GP outputs: ``(p, q)`` of ``1 + p + i q = (1 + kappa) e^{i phi}`` or the
        unwrapped angle and kappa (see the module docstring); 3-D ignores it.
    support : {"dense", "sparse"}
        Support set of :meth:`fit`: every 2nd valid point (at most ``max_support``,
        default 1,000), or the greedy selection of Kronander et al. with the thresholds
        (see the module docstring).
    cut_width : float
        2-D complex form, a map with zeros of ``1 + p + i q`` outside the identity ball:
        w > 0 (default 1) scales it down, before the guards see it, only near the segments
        of ``q = 0, p < -1`` that join its zeros,
        ``M = I + a(x) (M_GP - I)`` with ``a = 1 - (1 - a0) exp(-d^2 / (2 (w l)^2))``, d the
        distance to the nearest such segment point, l the GP's length scale and a0 the
        whole-map factor (see :meth:`_cut`); kept if the guards pass. With 0 the map is
        tried at full strength (round 13). Refused either way, the whole map is shrunk
        toward the OD until it has none.

    Attributes
    ----------
    gp_ : IncrementalGP
    length_scale_, signal_std_, noise_std_, min_speed_, identity_radius_ : float
        The values used.
    data_length_scale_ : float
        L, the RMS distance of the training points to the attractor.
    validation_ : dict
        Held-out velocity errors of the OD and of each candidate, what was chosen, the
        identity radius and the factor the map was shrunk by (``output_scale``, 1 at full
        strength), and the reasons for any refusal (``rejected``).
    cut_points_ : array, shape (m, 2)
        With ``cut_width`` > 0, the points (in the map's input coordinates) near which a
        kept map is scaled down (``cut_floor_`` there, ``cut_sigma_`` the Gaussian width);
        empty otherwise.
    n_features_in_ : int
    n_seen_ : int
        Points considered so far; ``n_skipped_`` of them had no direction.
    """

    kind = "gp_mds"

    def __init__(
        self,
        od: Any = None,
        length_scale: float | str = AUTO,
        signal_std: float | str = AUTO,
        noise_std: float | str = AUTO,
        speed_threshold: float = 0.3,
        angle_threshold: float = 0.3,
        min_speed: float | str = AUTO,
        kappa_min: float = -0.9,
        kappa_max: float = 10.0,
        max_support: int | None = None,
        relative_to_attractor: bool = False,
        identity_radius: float | str = AUTO,
        validate: bool = True,
        target_form: str = "complex",
        support: str = "dense",
        cut_width: float = 1.0,
    ) -> None:
        self.od = od
        self.length_scale = length_scale
        self.signal_std = signal_std
        self.noise_std = noise_std
        self.speed_threshold = speed_threshold
        self.angle_threshold = angle_threshold
        self.min_speed = min_speed
        self.kappa_min = kappa_min
        self.kappa_max = kappa_max
        self.max_support = max_support
        self.relative_to_attractor = relative_to_attractor
        self.identity_radius = identity_radius
        self.validate = validate
        self.target_form = target_form
        self.support = support
        self.cut_width = cut_width

    @property
    def dim(self) -> int:
        return int(check_od(self.od).dim)

    # -- learning ---------------------------------------------------------------------
    def _check_params(self) -> None:
        for name in ("length_scale", "signal_std", "noise_std", "min_speed", "identity_radius"):
            v = getattr(self, name)
            if not _is_auto(v):
                _positive(name, v, allow_zero=name in ("noise_std", "min_speed",
                                                       "identity_radius"))
        for name in ("speed_threshold", "angle_threshold", "cut_width"):
            _positive(name, getattr(self, name), allow_zero=True)
        if not -1.0 < self.kappa_min <= 0.0 <= self.kappa_max:
            raise ValueError(
                f"need -1 < kappa_min <= 0 <= kappa_max, got {self.kappa_min}, {self.kappa_max}"
            )
        if self.target_form not in ("complex", "angle"):
            raise ValueError(f"target_form must be 'complex' or 'angle', got "
                             f"{self.target_form!r}")
        if self.support not in ("dense", "sparse"):
            raise ValueError(f"support must be 'dense' or 'sparse', got {self.support!r}")
        if self.max_support is not None and not int(self.max_support) >= 0:
            raise ValueError(f"max_support must be >= 0 or None, got {self.max_support}")

    def fit(self, X: np.ndarray, y: np.ndarray, groups: np.ndarray | None = None) -> "GPMDS":
        """Learn the reshaping from scratch.

        Parameters
        ----------
        X : array, shape (n, d)
            Stacked demonstration positions.
        y : array, shape (n, d)
            Velocities at X.
        groups : array, shape (n,), optional
            Demonstration id per row (angles are unwrapped along each demonstration;
            without groups all rows are one demonstration).
        """
        od = check_od(self.od)
        self._check_params()
        X, V, groups = check_xy(X, y, groups, name_y="y")
        d = int(od.dim)
        if X.shape[1] != d:
            raise ValueError(f"X must have shape (n, {d}) like the OD, got {X.shape}")
        if d not in (2, 3):
            raise ValueError(f"GP-MDS needs d = 2 or 3, got d = {d}")
        groups = np.zeros(len(X), int) if groups is None else groups
        self.n_features_in_ = d
        L = float(np.sqrt(np.mean(np.sum((X - od.attractor) ** 2, axis=1))))
        speed = float(np.sqrt(np.mean(np.sum(V * V, axis=1))))
        self.data_length_scale_ = L
        # GP inputs in units of L when the length scale is chosen from the data (unit
        # invariance); a given length scale is in the units of X and used as it is.
        self.input_scale_ = L if _is_auto(self.length_scale) else 1.0
        self.min_speed_ = (_MIN_SPEED_FRACTION * speed if _is_auto(self.min_speed)
                           else float(self.min_speed))
        self.identity_radius_ = (_IDENTITY_FRACTION * L if _is_auto(self.identity_radius)
                                 else float(self.identity_radius))
        with threadpool_limits(limits=1, user_api="blas"):
            F, tg, Y = self._training_targets(X, V, groups)
            hp = self._marginal_likelihood(X, Y, tg.valid, L)
            self._set_cut(np.empty((0, d)), 1.0, 1.0)
            self.validation_ = {"od_velocity_error": None, "candidates": [], "chosen": None}
            ranked = [(0, hp)]
            if self.validate and len(set(groups.tolist())) >= 2:
                ranked = self._validated(hp, X, V, F, Y, tg.valid, groups)
            self._fit_first_accepted(ranked, hp, X, V, F, Y, tg.valid, groups)
        log.info("GP-MDS: %d support points of %d points (%d skipped), length scale %.4g, "
                 "signal std %.3g, noise std %.3g", self.n_support_, self.n_seen_,
                 self.n_skipped_, self.length_scale_, self.signal_std_, self.noise_std_)
        return self

    def _fit_first_accepted(self, ranked, hp_ml, X, V, F, Y, valid, groups) -> None:
        """Build the model with the first candidate of ``ranked`` ((index, hp) pairs, best
        held-out error first) that passes the guards: lower training error than the OD and
        every rollout converging (see the module docstring). With ``identity_radius="auto"``
        rollouts that do not converge get a larger ball: the next radius r of
        ``_IDENTITY_LADDER`` with 1.5 r (halfway through the blend from r to 2 r) beyond the
        farthest of them. In the 2-D complex form a map whose ``1 + p + i q`` has zeros
        outside the identity ball is cut (:meth:`_cut`; ``cut_width`` > 0) before it is
        tried, so no map with a zero is kept at full strength; refused (cut, or at full
        strength with ``cut_width=0``), it is shrunk toward the OD until it has none
        (:meth:`_zero_free_scale`, times ``_ZERO_MARGIN``) and tried once more. None
        passes: no support point (with the best candidate's, else the marginal-likelihood
        ``hp_ml``, hyper-parameters)."""
        reasons = []
        first_radius = self.identity_radius_
        ladder = [f * self.data_length_scale_ for f in _IDENTITY_LADDER] \
            if _is_auto(self.identity_radius) else []

        def guard(where) -> float | None:
            """0 if the current map passes; else the rollouts' miss (None: training error)."""
            err = relative_velocity_error(self.predict, X, V)
            if not err < od_err:
                reasons.append(f"{where}: training error {err:.4g} >= the OD's {od_err:.4g}")
                return None
            miss = self._rollout_miss(X, V, groups)
            if miss:
                reasons.append(f"{where}: rollouts from random starts did not all converge "
                               f"(the farthest ended {miss:.4g} from the attractor)")
                log.info("GP-MDS: %s", reasons[-1])
            return miss

        def accept(index, scale) -> None:
            self.validation_.update(chosen=index, identity_radius=self.identity_radius_,
                                    output_scale=scale)
            if reasons:
                self.validation_["rejected"] = reasons

        for index, hp in ranked[:_GUARD_TRIES]:
            self.length_scale_, self.signal_std_, self.noise_std_ = hp
            self._build(X, V, F, Y, valid, groups, hp)
            if not (self.validate and self.n_support_):
                self.validation_["chosen"] = index if self.validate else None
                return
            od_err = relative_velocity_error(self.od, X, V)
            self.identity_radius_ = first_radius
            # a 2-D map whose 1 + p + i q has zeros (outside the identity ball) is cut
            # before the guard sees it: round a zero the rotation is undefined, the field's
            # direction turns once round the point, and it can trap starts there or let
            # them circle it (every full-strength map of the benchmark's loop did). With
            # cut_width=0 such a map is tried at full strength, then shrunk (round 13).
            factor = _ZERO_MARGIN * self._zero_free_scale(X)
            cut = factor < _ZERO_MARGIN and self.cut_width > 0
            where = f"candidate {index}"
            if cut:
                factor = self._cut(X, factor)
                where += f", cut to {factor:.3g} within {float(self.cut_width):g} length scales"
            radius = first_radius
            while radius is not None:
                self.identity_radius_ = radius
                miss = guard(f"{where}, identity radius {radius:.4g}")
                if miss == 0.0:
                    if cut:
                        self.validation_["cut"] = {"floor": factor,
                                                   "width": float(self.cut_width),
                                                   "n_points": len(self.cut_points_)}
                    return accept(index, 1.0)
                if miss is None:
                    break  # a larger ball only brings the field closer to the OD's
                # the blend (r to 2 r) must pass the farthest end by halfway: a cycle that far
                # out is broken (LASA's S shape, 0.26 L: 0.2 L); one round the whole shape
                # is not (the benchmark's loop, 0.76 L), and is not tried
                radius = next((r for r in ladder if r > radius and 1.5 * r >= miss), None)
            # refused (cut or not): shrunk toward the OD as a whole until it has no zero
            # (targets, so the GP mean M - I, times the factor): no zero, no sink beside one
            # and no cycle round one. Outside the identity ball's blend and the kappa clamp
            # the field is affine in the factor and its error convex: a map that beat the
            # OD held out at full strength still does.
            self.identity_radius_ = first_radius
            if cut:
                self._set_cut(np.empty((0, 2)), 1.0, 1.0)
            if factor < _ZERO_MARGIN:
                self._shrink(factor)
                if guard(f"candidate {index}, shrunk to {factor:.3g}") == 0.0:
                    return accept(index, factor)
        self.identity_radius_ = first_radius
        hp = ranked[0][1] if ranked else hp_ml
        self.length_scale_, self.signal_std_, self.noise_std_ = hp
        self._build(X, V, F, Y, valid, groups, hp, max_support=0)
        self.validation_["chosen"] = "od"
        if reasons:
            self.validation_["rejected"] = reasons
        log.info("GP-MDS: no candidate accepted: no reshaping (the OD itself)")

    def _grid_outputs(self, X: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """``(axes, outputs)``: the GP outputs (p, q), shape (G, G, 2), on the
        ``_ZERO_GRID``-square grid over the data's box, doubled (2-D). Kept for the GP
        they came from (a quarter of a refused loop fit went into recomputing them);
        :meth:`_shrink` scales them with the targets."""
        memo = getattr(self, "_grid", None)
        if memo is not None and memo[0] is self.gp_ and memo[1] is self.gp_.alpha_ \
                and memo[2] is X and memo[5] is self.cut_points_:
            return memo[3], memo[4]
        lo, hi = X.min(axis=0), X.max(axis=0)
        axes = [np.linspace(c - h, c + h, _ZERO_GRID) for c, h in zip(0.5 * (lo + hi), hi - lo)]
        G = np.stack(np.meshgrid(*axes), axis=-1).reshape(-1, 2)
        Y = self._outputs(self._inputs(G)).reshape(_ZERO_GRID, _ZERO_GRID, 2)
        self._grid = (self.gp_, self.gp_.alpha_, X, axes, Y, self.cut_points_)
        return axes, Y

    def _shrink(self, factor: float) -> None:
        """Targets (so the GP mean, M - I) times ``factor``, the grid outputs with them."""
        memo = getattr(self, "_grid", None)
        fresh = memo is not None and memo[0] is self.gp_ and memo[1] is self.gp_.alpha_
        self.gp_.scale_targets(factor)
        if fresh:
            self._grid = (self.gp_, self.gp_.alpha_, memo[2], memo[3], memo[4] * factor,
                          memo[5])

    def _zero_free_scale(self, X: np.ndarray) -> float:
        """Complex form: the largest a <= 1 for which ``1 + a (p + i q)`` has no zero on
        the grid of :meth:`_zero_starts` outside the identity ball: ``1 / max(-p)`` where
        q changes sign between neighbouring grid points (p interpolated there) and p < -1.
        1.0 when there is no such point (or not the complex form)."""
        if not self._complex:
            return 1.0
        _, p = self._crossings(X)
        return 1.0 / max(1.0, float(np.max(-p))) if p.size else 1.0

    def _crossings(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(points, p)``: where q changes sign between neighbouring points of the grid of
        :meth:`_grid_outputs` with p < -1 there (p and the position interpolated), outside
        the identity ball; points in world coordinates, shape (m, 2). The segments of
        ``q = 0, p < -1`` these sample join the zeros of ``1 + p + i q`` (where p = -1)
        to each other or to the identity ball."""
        axes, Y = self._grid_outputs(X)
        x_star = np.asarray(self.od.attractor, dtype=float)
        points, values = [], []
        # neighbours along a row (x varies), then along a column (y varies)
        for a, b, along_x in ((Y[:, :-1], Y[:, 1:], True), (Y[:-1], Y[1:], False)):
            cross = np.sign(a[..., 1]) != np.sign(b[..., 1])
            row, col = np.nonzero(cross)
            (p0, q0), (p1, q1) = a[cross].T, b[cross].T
            t = q0 / (q0 - q1)
            if along_x:
                xy = np.column_stack([axes[0][col] + t * (axes[0][col + 1] - axes[0][col]),
                                      axes[1][row]])
            else:
                xy = np.column_stack([axes[0][col],
                                      axes[1][row] + t * (axes[1][row + 1] - axes[1][row])])
            p = p0 + t * (p1 - p0)
            keep = (p < -1.0) & (np.linalg.norm(xy - x_star, axis=1) > self.identity_radius_)
            points.append(xy[keep])
            values.append(p[keep])
        return np.vstack(points), np.concatenate(values)

    def _cut(self, X: np.ndarray, floor: float) -> float:
        """Scale the map down to ``floor`` near :meth:`_crossings` (``cut_width`` length
        scales wide) and return the floor used: ``1 + a (p + i q)`` can vanish only where
        q = 0 and a p = -1, and on those points a = ``floor``, 0.9 / max(-p) over them.
        While the grid still sees a zero, the floor is halved (at most ``_CUT_LOWERINGS``
        times; a zero left then is the guard's to judge). Measured on the benchmark's loop
        (development draws 200-209): the whole-map shrink cut SEDS's held-out error by
        9-16 %, the cut with 1 length scale by 33-51 % (kept on 10 of 10)."""
        points, _ = self._crossings(X)
        self._set_cut(self._inputs(points), floor, float(self.cut_width) * self.length_scale_)
        for _ in range(_CUT_LOWERINGS):
            if not self._zero_starts(X).size:
                break
            # a zero between the grid's crossings, where a has risen above the floor: on
            # a development draw of the loop (208) one a third of a cell from the nearest
            # crossing, with p = -5.97 and a = 0.167 there (the floor 0.152)
            floor *= 0.5
            self._set_cut(self.cut_points_, floor, self.cut_sigma_)
        return floor

    def _set_cut(self, points: np.ndarray, floor: float, sigma: float) -> None:
        self.cut_points_ = np.asarray(points, dtype=float).reshape(-1, self.n_features_in_)
        self.cut_floor_, self.cut_sigma_ = float(floor), float(sigma)
        self._cut_tree = cKDTree(self.cut_points_) if len(self.cut_points_) else None
        self._grid = None

    def _cut_factor(self, Xin: np.ndarray) -> np.ndarray | None:
        """a(x) of the cut (see ``cut_width``) at map inputs Xin (n, 2); None: no cut."""
        tree = getattr(self, "_cut_tree", None)
        if tree is None:
            return None
        Xin = np.asarray(Xin, dtype=float)
        if len(Xin) * len(self.cut_points_) <= _CUT_DIRECT:
            d = self._cut_distances(Xin)
        else:
            try:
                d = tree.query(Xin)[0]
            except ValueError:  # it refuses NaN and inf rows: those directly (NaN; inf: 1)
                finite = np.all(np.isfinite(Xin), axis=1)
                d = np.empty(len(Xin))
                d[~finite] = self._cut_distances(Xin[~finite])
                d[finite] = tree.query(Xin[finite])[0]
        return 1.0 - (1.0 - self.cut_floor_) * np.exp(-0.5 * (d / self.cut_sigma_) ** 2)

    def _cut_distances(self, Xin: np.ndarray) -> np.ndarray:
        """Distances from each row of Xin to the nearest cut point, computed directly (the
        KD-tree's bits for finite rows)."""
        D = Xin[:, None, :] - self.cut_points_[None, :, :]
        return np.sqrt(np.min(np.sum(D * D, axis=-1), axis=1))

    def _zero_starts(self, X: np.ndarray) -> np.ndarray:
        """Complex form: rollout starts round the zeros of ``1 + p + i q`` of index +1
        outside the identity ball, shape (8 k, 2) (k <= ``_ZERO_MAX``, nearest the data's
        centre first); other forms: none.

        The zeros are the cells of a ``_ZERO_GRID``-square grid over the data's box,
        doubled, round which the argument of ``1 + p + i q`` turns by +2 pi. At such a zero
        the rotation is undefined (kappa is clamped to kappa_min), the field's direction
        turns once round it and can make it a sink: on LASA's Snake 6 of 1,000 random starts
        stopped beside one, a basin the 100 random starts of the guard missed. (A zero of
        index -1 is a saddle of the directions and traps nothing.) Eight starts on a circle
        of one cell round each put the guard's rollouts where such a basin would be."""
        if not self._complex:
            return np.empty((0, X.shape[1]))
        lo, hi = X.min(axis=0), X.max(axis=0)
        axes, Y = self._grid_outputs(X)
        a = np.arctan2(Y[..., 1], 1.0 + Y[..., 0])

        def turn(u, v):
            return np.angle(np.exp(1j * (v - u)))

        winding = (turn(a[:-1, :-1], a[:-1, 1:]) + turn(a[:-1, 1:], a[1:, 1:])
                   + turn(a[1:, 1:], a[1:, :-1]) + turn(a[1:, :-1], a[:-1, :-1]))
        cells = np.argwhere(winding > np.pi)
        if not cells.size:
            return np.empty((0, 2))
        centres = np.column_stack([0.5 * (axes[0][cells[:, 1]] + axes[0][cells[:, 1] + 1]),
                                   0.5 * (axes[1][cells[:, 0]] + axes[1][cells[:, 0] + 1])])
        x_star = np.asarray(self.od.attractor, dtype=float)
        centres = centres[np.linalg.norm(centres - x_star, axis=1) > self.identity_radius_]
        centres = centres[np.argsort(np.linalg.norm(centres - 0.5 * (lo + hi), axis=1))]
        cell = np.array([ax[1] - ax[0] for ax in axes])
        angles = np.linspace(0.0, 2.0 * np.pi, 8, endpoint=False)
        ring = np.column_stack([np.cos(angles), np.sin(angles)]) * cell
        return (centres[:_ZERO_MAX, None, :] + ring[None, :, :]).reshape(-1, 2)

    def _rollout_miss(self, X: np.ndarray, V: np.ndarray, groups: np.ndarray) -> float:
        """How far from the attractor the RK4 rollouts that did not converge end (the
        largest distance; 0 if all converged, inf if one diverged).

        Rollouts start at the demonstrations' starts, at ``_GUARD_STARTS`` seeded random
        starts (box around the data, doubled) and round the zeros of :meth:`_zero_starts`,
        and run 10 times the longest demonstration's duration; one converged if it ends
        within 1 % of the data's extent from the attractor. (No groups: 0.)

        A start that comes within the identity radius of the attractor is taken as
        converged and no longer integrated: in that ball the field is the OD's, and SEDS
        and StableLinearDS decrease ``|x - x*|`` at least like ``exp(-margin t)``
        (``V = |z|^2`` with z = (x - x*) / L, L a scalar; see ``seds``,
        ``stable_linear``), so the ball is invariant and the start converges. (Round 14
        froze starts only within ``min(identity radius, 1 % of the extent)``, where they
        had already converged by the guard's own measure; the identity ball is about 3
        times larger on the benchmark's shapes.) For
        any other OD nothing is frozen. The guard also stops, refusing, once every start
        still out moved too little over a demonstration duration to arrive in the time
        left (:meth:`_stuck`: starts trapped at a sink; on the benchmark's loop the
        median SEDS + GP-MDS fit on development draws 200-209 went from 1.9 to 1.7 s).

        Steps: ``duration / _GUARD_STEPS`` (at least the demonstrations' step dt) until a
        start comes within ``_HANDOFF`` identity radii, the identity blend's outer edge;
        from its last position outside it the start goes on at dt (one per cell of a
        twentieth of the radius: starts that arrive together are one), and the first
        start found stuck refuses. On the loop's draw 104 the coarse steps (4 dt) jumped
        over a trap beside a close pair of zeros 1.6 radii from the attractor, which the
        zero search's grid cannot resolve, and 26 of the benchmark's 100 random starts
        (at dt) stopped there."""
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
        x_star = np.asarray(self.od.attractor, dtype=float)
        field = self.as_emds().velocity_at_h  # = predict, without its per-call checks
        frozen = self._frozen_radius(extent)
        coarse = max(dt, duration / _GUARD_STEPS)
        # coarse steps outside the identity blend (r to 2 r); the starts that reach it go
        # on from their last position outside it at the demonstrations' step
        miss, near = self._integrate(field, starts, x_star, coarse, duration, extent,
                                     frozen, _HANDOFF * frozen if dt < coarse else frozen)
        if miss or not len(near):
            return miss
        # starts that arrive together are one: one per cell of frozen / 20 goes on
        _, first = np.unique(np.floor(near / (frozen / 20.0)), axis=0, return_index=True)
        return self._integrate(field, near[np.sort(first)], x_star, dt, duration, extent,
                               frozen, frozen, every=False)[0]

    def _integrate(self, field, P, x_star, step, duration, extent, frozen, handoff,
                   every=True):
        """``(miss, handed)``: RK4 at ``step`` over 10 durations from the starts P; a start
        is done once within ``frozen`` of the attractor, and handed on (its position
        before the step, in ``handed``) once within ``handoff`` (>= ``frozen``) instead.
        ``miss`` as in :meth:`_rollout_miss` for the starts not handed on; the
        integration stops early when every start still out is stuck (:meth:`_stuck`), or
        with ``every=False`` when one is."""
        n_steps = int(np.ceil(10 * duration / step))
        per = max(1, int(round(duration / step)))  # steps per demonstration duration
        ids, last = np.arange(len(P)), P.copy()  # positions one duration ago, per start
        handed = []
        for k in range(n_steps):
            k1 = field(P, 1.0)
            k2 = field(P + 0.5 * step * k1, 1.0)
            k3 = field(P + 0.5 * step * k2, 1.0)
            k4 = field(P + step * k3, 1.0)
            before, P = P, P + (step / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            if not np.all(np.isfinite(P)):
                return float("inf"), before[:0]
            dist = np.linalg.norm(P - x_star, axis=1)
            if handoff > frozen:  # also a start that stepped over the blend: its
                handed.append(before[dist < handoff])  # position outside it goes on
            keep = dist >= handoff
            P, dist, ids = P[keep], dist[keep], ids[keep]
            if not len(P) or (k % 20 == 0 and np.all(dist < 0.01 * extent)):
                return 0.0, np.vstack([before[:0]] + handed)
            if (k + 1) % per == 0:
                stuck = self._stuck(P, last[ids], dist, 0.01 * extent, (n_steps - k - 1) / per,
                                    every)
                if stuck is not None:
                    return stuck, before[:0]
                last[ids] = P
        dist = np.linalg.norm(P - x_star, axis=1)
        missed = dist[dist >= 0.01 * extent]
        return (float(missed.max()) if missed.size else 0.0), np.vstack([P[:0]] + handed)

    def _frozen_radius(self, extent: float) -> float:
        """The guard's frozen ball (see :meth:`_rollout_miss`): the identity radius for
        SEDS and StableLinearDS, else 0 (``extent``: the data's, unused here)."""
        return self.identity_radius_ if isinstance(self.od, (SEDS, StableLinearDS)) else 0.0

    @staticmethod
    def _stuck(P, before, dist, tol, durations_left, every=True) -> float | None:
        """The guard's verdict without the remaining steps, when it cannot change: every
        start farther than ``tol`` from the attractor moved, over the last demonstration
        duration, too little to come within ``tol`` in the ``durations_left`` at that pace
        (a start trapped at a sink, e.g. beside a zero of ``1 + p + i q``). Returns the
        farthest such start's distance, or None (integrate on). Only when some start
        moves at all is the full horizon still needed. With ``every=False`` one stuck
        start is enough (the guard's fine approach: the verdict is a refusal either way,
        and the farthest stuck start's distance sizes the next identity ball)."""
        out = dist >= tol
        if not np.any(out):
            return None
        moved = np.linalg.norm(P[out] - before[out], axis=1)
        stuck = moved * (durations_left + 1.0) < dist[out] - tol
        if np.all(stuck) if every else np.any(stuck):
            return float(dist[out][stuck].max())
        return None

    def _marginal_likelihood(self, X, Y, valid, L) -> tuple[float, float, float]:
        """(length_scale, signal_std, noise_std): given ones, the rest by marginal likelihood
        (scikit-learn's optimiser within bounds; one at a bound is not warned about)."""
        given = [None if _is_auto(v) else float(v)
                 for v in (self.length_scale, self.signal_std, self.noise_std)]
        if all(v is not None for v in given):
            return tuple(given)
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

        idx = np.flatnonzero(valid)
        if idx.size < 3:
            ls, sig, noise = 0.3 * L, 1.0, 0.1
        else:
            idx = idx[np.linspace(0, idx.size - 1, min(idx.size, _ML_POINTS)).astype(int)]
            U = standardise(self._inputs(X[idx]), L)
            ls0, sig0, noise0 = given
            kernel = (ConstantKernel(1.0 if sig0 is None else sig0**2,
                                     (1e-2, 1e2) if sig0 is None else "fixed")
                      * RBF(0.3 if ls0 is None else ls0 / L,
                            (0.02, 3.0) if ls0 is None else "fixed")
                      + WhiteKernel(1e-2 if noise0 is None else max(noise0**2, 1e-12),
                                    (1e-4, 1.0) if noise0 is None else "fixed"))
            with warnings.catch_warnings():
                # a value at a bound of this search is no failure: it is candidate 0 of the
                # held-out validation, which compares it with a grid (``validation_``)
                warnings.simplefilter("ignore", ConvergenceWarning)
                gpr = GaussianProcessRegressor(kernel, normalize_y=False).fit(U, Y[idx])
            k = gpr.kernel_
            ls = float(k.k1.k2.length_scale) * L
            sig, noise = float(np.sqrt(k.k1.k1.constant_value)), float(np.sqrt(k.k2.noise_level))
        out = tuple(g if g is not None else v for g, v in zip(given, (ls, sig, noise)))
        return out

    def _validated(self, hp, X, V, F, Y, valid, groups) -> list[tuple[int, tuple]]:
        """Candidates (index, hp) that beat the OD on held-out demonstrations, best first.

        The candidates are the marginal-likelihood choice and, for each hyper-parameter
        left "auto", a grid: length scales ``_GRID`` (units of L) times noise stds
        ``_NOISE_RATIOS`` (units of the signal std). Each candidate's dense GP is built on
        the other demonstrations (at most 3 folds) and scored by its velocity error on the
        held-out ones. With ``support="dense"`` that is the model used; with ``"sparse"`` the
        best-scored candidates (at most ``_VERIFY``) are then built by the greedy selection
        and scored again, in that order, until one beats the OD."""
        ids = list(dict.fromkeys(groups.tolist()))
        folds = [np.isin(groups, [ids[i] for i in c])
                 for c in np.array_split(np.arange(len(ids)), min(len(ids), 3))]
        ls, sig, noise = hp
        L = self.data_length_scale_
        scales = [f * L for f in _GRID] if _is_auto(self.length_scale) else [ls]
        noises = [r * sig for r in _NOISE_RATIOS] if _is_auto(self.noise_std) else [noise]
        cands = [hp] + [(a, sig, b) for a in scales for b in noises if (a, sig, b) != hp]
        od_err = float(np.mean([relative_velocity_error(self.od, X[t], V[t]) for t in folds]))

        def held_out(c, support) -> float:
            errs = []
            for t in folds:
                self._build(X[~t], V[~t], F[~t], Y[~t], valid[~t], groups[~t], c,
                            support=support)
                errs.append(relative_velocity_error(self.predict, X[t], V[t]))
            return float(np.mean(errs))

        dense = [held_out(c, "dense") for c in cands]
        order = sorted(range(len(cands)), key=dense.__getitem__)
        if self.support == "dense":
            results = {i: dense[i] for i in order}
        else:
            results = {}
            for i in order[:_VERIFY]:
                results[i] = held_out(cands[i], "sparse")
                if results[i] < od_err:
                    break  # only the first candidate that beats the OD goes to the guards
        self.validation_ = {
            "od_velocity_error": od_err,
            "candidates": [{"length_scale": c[0], "signal_std": c[1], "noise_std": c[2],
                            "dense_velocity_error": e, "velocity_error": results.get(i)}
                           for i, (c, e) in enumerate(zip(cands, dense))],
            "chosen": "od",
        }
        log.info("GP-MDS validation: OD held-out error %.4g, dense %s, %s %s", od_err,
                 [round(e, 4) for e in dense], self.support,
                 {i: round(e, 4) for i, e in results.items()})
        return [(i, cands[i]) for i in sorted(results, key=results.__getitem__)
                if results[i] < od_err]

    def _build(self, X, V, F, Y, valid, groups, hp, max_support=None, support=None) -> None:
        """The GP on the targets Y (n, n_out) with hyper-parameters hp: on every
        ``_DENSE_STRIDE``-th valid point (``support="dense"``) or on the points the greedy
        selection picks (``"sparse"``); ``support`` None: ``self.support``."""
        n_out = 2 if self.n_features_in_ == 2 else 4
        ls, sig, noise = hp  # the GP works on inputs in units of L (input_scale_)
        if max_support is None:
            max_support = self.max_support
        Xin = self._fit_inputs(X)
        if (self.support if support is None else support) == "dense":
            self.gp_ = IncrementalGP.from_points(
                *self._dense_points(Xin, Y, valid, max_support), ls / self.input_scale_, sig,
                noise)
            self.n_seen_, self.n_skipped_ = len(X), int(np.sum(~valid))
            return
        self.gp_ = IncrementalGP(ls / self.input_scale_, sig, noise, n_out, self.n_features_in_)
        self.n_seen_ = 0
        self.n_skipped_ = 0
        Fh = F / np.maximum(np.linalg.norm(F, axis=1, keepdims=True), 1e-300)
        Vh = V / np.maximum(np.linalg.norm(V, axis=1, keepdims=True), 1e-300)
        for g in dict.fromkeys(groups.tolist()):
            idx = np.flatnonzero(groups == g)
            self._select(Xin[idx], Y[idx], Fh[idx], Vh[idx], valid[idx], max_support)

    @staticmethod
    def _dense_points(Xin, Y, valid, max_support=None) -> tuple[np.ndarray, np.ndarray]:
        """Every ``_DENSE_STRIDE``-th valid point in row order; ``max_support`` (default
        ``_DENSE_MAX``) of them, evenly spaced, if that is fewer."""
        idx = np.flatnonzero(valid)[::_DENSE_STRIDE]
        cap = _DENSE_MAX if max_support is None else int(max_support)
        if idx.size > cap:
            idx = idx[np.linspace(0, idx.size - 1, cap).round().astype(int)]
        return Xin[idx], Y[idx]

    def _select(self, Xin, Y, Fh, Vh, valid, max_support) -> None:
        self.n_seen_ += len(Xin)
        self.n_skipped_ += int(np.sum(~valid))
        for i in np.flatnonzero(valid):
            if max_support is not None and self.gp_.n_support >= int(max_support):
                break
            pred = self.gp_.predict_one(Xin[i])
            if self._mispredicted(pred, Y[i], Fh[i], Vh[i]):
                self.gp_.add(Xin[i], Y[i], update_alpha=False)
                self.gp_.update_alpha()

    def partial_fit(
        self, X: np.ndarray, y: np.ndarray, groups: np.ndarray | None = None
    ) -> "GPMDS":
        """Add demonstrations to the model without refitting (see the module docstring)."""
        if not hasattr(self, "gp_"):
            return self.fit(X, y, groups)
        X, V, groups = check_xy(X, y, groups, name_y="y")
        if X.shape[1] != self.n_features_in_:
            raise ValueError(f"X must have shape (n, {self.n_features_in_}), got {X.shape}")
        groups = np.zeros(len(X), int) if groups is None else groups
        n_before = self.gp_.n_support
        with threadpool_limits(limits=1, user_api="blas"):
            for g in dict.fromkeys(groups.tolist()):
                idx = np.flatnonzero(groups == g)
                self._add_demonstration(X[idx], V[idx])
        log.info("GP-MDS: %d support points (+%d) after %d points seen, %d skipped",
                 self.gp_.n_support, self.gp_.n_support - n_before, self.n_seen_,
                 self.n_skipped_)
        return self

    def _add_demonstration(self, X: np.ndarray, V: np.ndarray) -> None:
        F = self.od(X)
        tg = reshaping_targets(F, V, None, self.min_speed_)
        Xin = self._fit_inputs(X)
        rot = tg.rotation
        valid = np.flatnonzero(tg.valid)
        if self.n_features_in_ == 2 and valid.size and not self._complex:
            # angle form: put the unwrapped angles on the model's branch (median difference)
            pred = self.gp_.predict(Xin[valid])[:, 0]
            rot = rot + 2.0 * np.pi * np.round(np.median(pred - rot[valid]) / (2.0 * np.pi))
        Y = np.round(self._targets(F, tg, rot), 9)  # as in fit
        Fh = F / np.maximum(np.linalg.norm(F, axis=1, keepdims=True), 1e-300)
        Vh = V / np.maximum(np.linalg.norm(V, axis=1, keepdims=True), 1e-300)
        self._select(Xin, Y, Fh, Vh, tg.valid, self.max_support)

    def _mispredicted(self, pred: np.ndarray, y: np.ndarray, f_hat: np.ndarray,
                      v_hat: np.ndarray) -> bool:
        if self._complex:  # compare speed factors and wrapped angles of 1 + p + i q
            zp, z = complex(1.0 + pred[0], pred[1]), complex(1.0 + y[0], y[1])
            k_pred = min(max(abs(zp) - 1.0, self.kappa_min), self.kappa_max)
            k = abs(z) - 1.0
            if abs(k_pred - k) / (1.0 + k) > self.speed_threshold:
                return True
            # angle of zp / z, in (-pi, pi]; zp = 0 (no direction) counts as mispredicted
            return zp == 0 or abs(cmath.phase(zp / z)) > self.angle_threshold
        k_pred = np.clip(pred[-1], self.kappa_min, self.kappa_max)
        if abs(k_pred - y[-1]) / (1.0 + y[-1]) > self.speed_threshold:
            return True
        if self.n_features_in_ == 2:
            return abs(pred[0] - y[0]) > self.angle_threshold
        d = rodrigues(pred[None, :3])[0] @ f_hat
        return float(np.arccos(np.clip(d @ v_hat, -1.0, 1.0))) > self.angle_threshold

    # -- the reshaping-map protocol -----------------------------------------------------
    def _inputs(self, X: np.ndarray) -> np.ndarray:
        return X - self.od.attractor if self.relative_to_attractor else X

    def _check_fitted(self) -> None:
        if not hasattr(self, "gp_"):
            raise NotFittedError("GPMDS is not fitted: call fit(X, y) or load an artifact")

    def _fit_inputs(self, X: np.ndarray) -> np.ndarray:
        """Training inputs in the GP's units, rounded when standardised (see _od_base)."""
        if self.input_scale_ == 1.0:
            return self._inputs(X)
        return standardise(self._inputs(X), self.input_scale_)

    def _gp_inputs(self, X: np.ndarray) -> np.ndarray:
        """Map inputs (X, or X - x* when relative) in the GP's units."""
        return np.asarray(X, dtype=float) / self.input_scale_

    def _outputs(self, X: np.ndarray) -> np.ndarray:
        self._check_fitted()
        Y = self.gp_.predict_mean(self._gp_inputs(X))
        a = self._cut_factor(X)
        return Y if a is None else Y * a[:, None]

    @property
    def _complex(self) -> bool:
        return self.n_features_in_ == 2 and self.target_form == "complex"

    def _training_targets(self, X: np.ndarray, V: np.ndarray, groups: np.ndarray):
        """``(F, tg, Y)``: the OD's velocities at X, the reshaping targets and the GP
        targets, rounded like the inputs (see ``_od_base.standardise``: unit changes cannot
        flip a support-point decision through the last bits of the targets)."""
        F = self.od(X)
        tg = reshaping_targets(F, V, groups, self.min_speed_)
        return F, tg, np.round(self._targets(F, tg), 9)

    def _targets(self, F: np.ndarray, tg, rotation: np.ndarray | None = None) -> np.ndarray:
        """GP targets (n, n_out): ``(p, q)`` (complex form, 2-D) or ``(rotation, kappa)``."""
        kappa = np.clip(tg.kappa, self.kappa_min, self.kappa_max)
        rot = tg.rotation if rotation is None else rotation
        if not self._complex:
            return np.column_stack([rot, kappa])
        z = np.where(tg.valid, (1.0 + kappa) * np.exp(1j * rot), 1.0)  # M = z, |z| clamped
        return np.column_stack([z.real - 1.0, z.imag])

    def evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(rotation(X), speed(X))`` from one GP evaluation (used by the Modulation)."""
        Y = self._outputs(X)
        if self._complex:
            return np.arctan2(Y[:, 1], 1.0 + Y[:, 0]), np.hypot(1.0 + Y[:, 0], Y[:, 1]) - 1.0
        return (Y[:, 0] if self.n_features_in_ == 2 else Y[:, :3]), Y[:, -1]

    def rotation(self, X: np.ndarray) -> np.ndarray:
        """phi(x), shape (n,), for d = 2; rotation vector phi mu_R, shape (n, 3), for d = 3."""
        return self.evaluate(X)[0]

    def speed(self, X: np.ndarray) -> np.ndarray:
        """kappa(x), shape (n,), unclamped GP mean (the Modulation clamps it)."""
        return self.evaluate(X)[1]

    def std(self, X: np.ndarray) -> np.ndarray:
        """Posterior std of the latent GPs (shared by all outputs), shape (n,)."""
        self._check_fitted()
        return self.gp_.predict(self._gp_inputs(X), return_std=True)[1]

    def influence_bound(self, X: np.ndarray) -> np.ndarray:
        """Upper bound of every |GP output| at X, shape (n,): how active the map still is
        (2-D complex form: ``|M - I| = |p + i q| <= sqrt(2)`` times it, kappa clamp aside).

        ``signal_std^2 * sum_i max_j |alpha_ij| exp(-|x - x_i|^2 / (2 length_scale^2))``.
        """
        self._check_fitted()
        A = np.max(np.abs(self.gp_.alpha_), axis=1)
        return self.gp_.kernel(self._gp_inputs(X), self.gp_.X_) @ A

    @property
    def n_support_(self) -> int:
        return self.gp_.n_support

    @property
    def support_(self) -> np.ndarray:
        """Support points, shape (n_support, d) (attractor-centred if relative)."""
        return self.gp_.X_ * self.input_scale_

    # -- use as a DS ---------------------------------------------------------------------
    def modulation(self, identity_radius: float | None = None) -> Modulation:
        """The :class:`emds_lab.ds.Modulation` using this map with its kappa clamp.

        ``identity_radius`` None: the fitted ``identity_radius_`` (local stability kept).
        """
        self._check_fitted()
        radius = self.identity_radius_ if identity_radius is None else identity_radius
        return Modulation(self, kappa_min=self.kappa_min, kappa_max=self.kappa_max,
                          identity_radius=radius,
                          relative_to_attractor=self.relative_to_attractor)

    def as_emds(self, activation=None, identity_radius: float | None = None) -> EMDS:
        """EMDS ``M(x, h_s(s)) f(x)`` with this reshaping (LMDS when activation is None)."""
        return EMDS(self.od, self.modulation(identity_radius), activation)

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Reshaped velocities at full activation (LMDS), shape (n, d)."""
        self._check_fitted()
        X = check_points(X, self.n_features_in_)
        return self.as_emds().velocity_at_h(X, 1.0)

    # -- artifacts -------------------------------------------------------------------------
    def hyperparameters(self) -> dict[str, Any]:
        """Constructor arguments except ``od`` (JSON values; "auto" kept as given)."""
        def num(v):
            return v if _is_auto(v) else float(v)
        return {
            "length_scale": num(self.length_scale), "signal_std": num(self.signal_std),
            "noise_std": num(self.noise_std), "speed_threshold": float(self.speed_threshold),
            "angle_threshold": float(self.angle_threshold), "min_speed": num(self.min_speed),
            "kappa_min": float(self.kappa_min), "kappa_max": float(self.kappa_max),
            "max_support": None if self.max_support is None else int(self.max_support),
            "relative_to_attractor": bool(self.relative_to_attractor),
            "identity_radius": num(self.identity_radius), "validate": bool(self.validate),
            "target_form": str(self.target_form), "support": str(self.support),
            "cut_width": float(self.cut_width),
        }

    def fitted_values(self) -> dict[str, Any]:
        """The hyper-parameter values used and the validation record (for artifacts, logs)."""
        self._check_fitted()
        return {"input_scale": float(self.input_scale_),
                "length_scale_fitted": float(self.length_scale_),
                "signal_std_fitted": float(self.signal_std_),
                "noise_std_fitted": float(self.noise_std_),
                "min_speed_fitted": float(self.min_speed_),
                "identity_radius_fitted": float(self.identity_radius_),
                "data_length_scale": float(self.data_length_scale_),
                "validation": self.validation_}

    def get_state(self) -> tuple[str, dict[str, Any], dict[str, np.ndarray]]:
        """``(kind, params, arrays)`` without the OD (the registry nests the OD)."""
        self._check_fitted()
        gp_params, gp_arrays = self.gp_.get_state()
        params = self.hyperparameters()
        params.update(self.fitted_values())
        params.update({"gp": gp_params, "n_seen": self.n_seen_, "n_skipped": self.n_skipped_,
                       "cut_floor": self.cut_floor_, "cut_sigma": self.cut_sigma_})
        arrays = {f"gp.{k}": v for k, v in gp_arrays.items()}
        arrays["cut_points"] = self.cut_points_
        return self.kind, params, arrays

    @classmethod
    def from_state(cls, od, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> "GPMDS":
        """Rebuild on ``od`` from :meth:`get_state` output (bit-identical predictions),
        validated: positive hyper-parameters, a consistent support set and factor."""
        where = cls.kind
        hp = {k: params[k] for k in cls().hyperparameters() if k in params}
        hp.setdefault("target_form", "angle")  # artifacts written before the complex form
        hp.setdefault("support", "sparse")  # artifacts written before the dense support
        model = cls(od, **hp)
        try:
            model._check_params()
        except ValueError as exc:
            raise ArtifactError(f"{where}: {exc}") from exc
        check_od(od, where)
        if not isinstance(params.get("gp"), dict):
            raise ArtifactError(f"{where}: param 'gp' missing or not an object", None, "gp")
        gp_arrays = {k[3:]: v for k, v in arrays.items() if k.startswith("gp.")}
        model.gp_ = IncrementalGP.from_state(params["gp"], gp_arrays, where=where)
        model.n_features_in_ = int(od.dim)
        if model.gp_.input_dim != model.n_features_in_:
            raise ArtifactError(f"{where}: gp input_dim {model.gp_.input_dim} differs from the "
                                f"OD's dimension {model.n_features_in_}", None, "gp.input_dim")
        model.input_scale_ = check_param(params, "input_scale", where, 1.0)
        model.length_scale_ = model.gp_.length_scale * model.input_scale_
        model.signal_std_ = model.gp_.signal_std
        model.noise_std_ = model.gp_.noise_std
        model.min_speed_ = float(check_param(params, "min_speed_fitted", where,
                                             1e-3 if _is_auto(model.min_speed)
                                             else model.min_speed, positive=False))
        model.identity_radius_ = float(check_param(
            params, "identity_radius_fitted", where,
            0.0 if _is_auto(model.identity_radius) else model.identity_radius, positive=False))
        model.data_length_scale_ = check_param(params, "data_length_scale", where, 1.0)
        model.validation_ = params.get("validation")
        model.n_seen_ = int(params.get("n_seen", 0))
        model.n_skipped_ = int(params.get("n_skipped", 0))
        # the cut (artifacts written before it have none)
        d = model.n_features_in_
        points = np.asarray(arrays.get("cut_points", np.empty((0, d))), dtype=float)
        if points.ndim != 2 or points.shape[1] != d or not np.all(np.isfinite(points)):
            raise ArtifactError(f"{where}: array 'cut_points' has shape {points.shape}, expected "
                                f"(m, {d}) finite", None, "cut_points")
        floor = check_param(params, "cut_floor", where, 1.0)
        sigma = check_param(params, "cut_sigma", where, 1.0)
        if len(points) and not floor <= 1.0:
            raise ArtifactError(f"{where}: param 'cut_floor' = {floor}, expected in (0, 1]",
                                None, "cut_floor")
        model._set_cut(points, floor, sigma)
        return model
