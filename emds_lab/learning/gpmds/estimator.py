"""The GP-MDS estimator: fit, predict, partial_fit and use as a reshaping map."""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator
from sklearn.exceptions import NotFittedError
from threadpoolctl import threadpool_limits

from emds_lab.ds import EMDS, Modulation

from .._od_base import check_points, check_xy, standardise
from ..convergence import METHODS
from ..targets import reshaping_targets
from ._params import AUTO, IDENTITY_FRACTION, check_od, is_auto, positive
from .acceptance import HeldOutRollouts
from .guard import RolloutGuard
from .hyperparameters import HyperParameterSearch
from .rescue import fit_first_accepted
from .state import ArtifactState
from .support import SupportSelection
from .zeros import ZeroCut

log = logging.getLogger(__package__)

__all__ = ["GPMDS"]

_MIN_SPEED_FRACTION = 0.01
# the 3-D velocity form learns nothing where the demonstrations move slower than this
# fraction of their RMS speed: there (at rest at both ends) the demonstrated directions are
# noise, and a map learning them traps rollouts short of the attractor; the OD's field is
# kept. Chosen on the development draws of ``emds-lab-bench learning``'s 3-D set.
_VELOCITY_MIN_SPEED_FRACTION = 0.25
TARGET_FORMS = (AUTO, "complex", "angle", "velocity")


class GPMDS(HyperParameterSearch, HeldOutRollouts, SupportSelection, ZeroCut, RolloutGuard,
            ArtifactState, BaseEstimator):
    """Learned reshaping map (GP-MDS) on top of a fitted original dynamics.

    scikit-learn estimator: ``fit(X, y, groups=None)`` with positions X (n, d) and
    velocities y (n, d); ``predict(X)`` gives the reshaped velocities (LMDS, h = 1).

    Parameters
    ----------
    od : OriginalDynamics
        f(x), shape (n, d) -> (n, d), d = 2 or 3, already fitted (it is not refitted).
    length_scale, signal_std, noise_std : float or "auto"
        Squared-exponential kernel hyper-parameters (shared by all outputs); length scale
        in the units of X. "auto": by marginal likelihood (see :mod:`emds_lab.learning.gpmds`).
    speed_threshold : float
        ``support="sparse"``: relative speed error above which a point joins the model.
    angle_threshold : float
        ``support="sparse"``: angle error (rad) above which a point joins the model.
    min_speed : float or "auto"
        Points with ``|f(x)|`` or ``|xdot|`` below this are skipped (no direction);
        "auto": 1 % of the RMS demonstrated speed (3-D velocity form: 25 %).
    kappa_min, kappa_max : float
        Clamp of kappa, applied to the targets and by the Modulation.
    max_support : int, optional
        Stop adding points once the support set has this size.
    relative_to_attractor : bool
        Learn on ``x - od.attractor``: the learned reshaping then moves with the attractor.
    identity_radius : float or "auto"
        M = I within this distance of the attractor (see :mod:`emds_lab.learning.gpmds`).
    validate : bool
        Check the hyper-parameters on held-out demonstrations (never worse than the OD).
    target_form : {"auto", "complex", "angle", "velocity"}
        GP outputs. 2-D: ``(p, q)`` of ``1 + p + i q = (1 + kappa) e^{i phi}`` ("auto",
        "complex") or the unwrapped angle and kappa ("angle"). 3-D: the demonstrated
        velocity and a constant ("auto", "velocity"), or the rotation vector and kappa
        ("complex", "angle"); see :mod:`emds_lab.learning.gpmds`.
    support : {"dense", "sparse"}
        Support set of :meth:`fit`: every 2nd valid point (at most ``max_support``,
        default 1,000), or the greedy selection of Kronander et al. with the thresholds
        (see :mod:`emds_lab.learning.gpmds`).
    cut_width : float
        2-D complex form, a map with zeros of ``1 + p + i q`` outside the identity ball:
        w > 0 (default 1) scales it down, before the guards see it, only near the segments
        of ``q = 0, p < -1`` that join its zeros,
        ``M = I + a(x) (M_GP - I)`` with ``a = 1 - (1 - a0) exp(-d^2 / (2 (w l)^2))``, d the
        distance to the nearest such segment point, l the GP's length scale and a0 the
        whole-map factor (see :mod:`.zeros`); kept if the guards pass. With 0 the map is
        tried at full strength. Refused either way, the whole map is shrunk toward the OD
        until it has none (:mod:`.rescue`).
    guard_method : {"euler", "rk4"}
        Integrator of the rollout guard and of the held-out rollouts: explicit Euler is how
        a controller runs the field (one evaluation per control period).
    guard_dt : float or "auto"
        Their step: "auto" the demonstrations' sampling step; a task that runs the model
        on a plant passes the plant's control period.

    Attributes
    ----------
    gp_ : IncrementalGP
    length_scale_, signal_std_, noise_std_, min_speed_, identity_radius_ : float
        The values used.
    data_length_scale_ : float
        L, the RMS distance of the training points to the attractor.
    velocity_scale_ : float
        s, the RMS demonstrated speed (the 3-D velocity form's targets are in units of s).
    validation_ : dict
        Held-out velocity errors of the OD and of each candidate, what was chosen, the
        identity radius, the factor the map was shrunk by (``output_scale``, 1 at full
        strength), the rescue that made it pass (``rescue``) and the reasons for any
        refusal (``rejected``).
    rescue_ : str or None
        The rescue of :data:`.rescue.RESCUES` that made the kept map pass the guards
        (``"cut"``, ``"identity_ball"`` or ``"shrink"``); None if it passed as fitted or no
        map was kept.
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
        target_form: str = AUTO,
        support: str = "dense",
        cut_width: float = 1.0,
        guard_method: str = "euler",
        guard_dt: float | str = AUTO,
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
        self.guard_method = guard_method
        self.guard_dt = guard_dt

    @property
    def dim(self) -> int:
        return int(check_od(self.od).dim)

    # -- learning ---------------------------------------------------------------------
    def _check_params(self) -> None:
        for name in ("length_scale", "signal_std", "noise_std", "min_speed", "identity_radius"):
            v = getattr(self, name)
            if not is_auto(v):
                positive(name, v, allow_zero=name in ("noise_std", "min_speed",
                                                       "identity_radius"))
        for name in ("speed_threshold", "angle_threshold", "cut_width"):
            positive(name, getattr(self, name), allow_zero=True)
        if not -1.0 < self.kappa_min <= 0.0 <= self.kappa_max:
            raise ValueError(
                f"need -1 < kappa_min <= 0 <= kappa_max, got {self.kappa_min}, {self.kappa_max}"
            )
        if self.target_form not in TARGET_FORMS:
            raise ValueError(f"target_form must be one of {TARGET_FORMS}, got "
                             f"{self.target_form!r}")
        if self.guard_method not in METHODS:
            raise ValueError(f"guard_method must be one of {METHODS}, got {self.guard_method!r}")
        if not is_auto(self.guard_dt):
            positive("guard_dt", self.guard_dt)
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
        if d == 2 and self.target_form == "velocity":
            raise ValueError("target_form 'velocity' is the 3-D form; in 2-D use 'auto', "
                             "'complex' or 'angle'")
        groups = np.zeros(len(X), int) if groups is None else groups
        self.n_features_in_ = d
        L = float(np.sqrt(np.mean(np.sum((X - od.attractor) ** 2, axis=1))))
        speed = float(np.sqrt(np.mean(np.sum(V * V, axis=1))))
        self.data_length_scale_ = L
        self.velocity_scale_ = speed
        # GP inputs in units of L when the length scale is chosen from the data (unit
        # invariance); a given length scale is in the units of X and used as it is.
        self.input_scale_ = L if is_auto(self.length_scale) else 1.0
        fraction = _VELOCITY_MIN_SPEED_FRACTION if self._velocity else _MIN_SPEED_FRACTION
        self.min_speed_ = fraction * speed if is_auto(self.min_speed) else float(self.min_speed)
        self.identity_radius_ = (IDENTITY_FRACTION * L if is_auto(self.identity_radius)
                                 else float(self.identity_radius))
        with threadpool_limits(limits=1, user_api="blas"):
            F, tg, Y = self._training_targets(X, V, groups)
            hp = self._marginal_likelihood(X, Y[:, :3] if self._velocity else Y, tg.valid, L)
            self._set_cut(np.empty((0, d)), 1.0, 1.0)
            self.validation_ = {"od_velocity_error": None, "candidates": [], "chosen": None}
            ranked, verdict = [(0, hp)], None
            self._od_held_out = None
            if self.validate and len(set(groups.tolist())) >= 2:
                ranked = self._validated(hp, X, V, F, Y, tg.valid, groups)

                def verdict(c):
                    return self._rollout_verdict(c, X, V, groups)
            fit_first_accepted(self, ranked, hp, X, V, F, Y, tg.valid, groups, verdict)
            self._od_held_out = self._folds = None
        log.info("GP-MDS: %d support points of %d points (%d skipped), length scale %.4g, "
                 "signal std %.3g, noise std %.3g", self.n_support_, self.n_seen_,
                 self.n_skipped_, self.length_scale_, self.signal_std_, self.noise_std_)
        return self

    def partial_fit(
        self, X: np.ndarray, y: np.ndarray, groups: np.ndarray | None = None
    ) -> "GPMDS":
        """Add demonstrations to the model without refitting.

        Only the new points are considered, selected greedily (``support="sparse"``'s
        thresholds); nothing is refitted and no hyper-parameter re-optimised. A shrunk map
        gets the new points at full strength; a cut is kept as it is. In the 2-D angle
        form each new demonstration's unwrapped angles are moved by the multiple of 2 pi
        nearest the median difference to the model's prediction along it."""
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
        return self.n_features_in_ == 2 and self.target_form in (AUTO, "complex")

    @property
    def _velocity(self) -> bool:
        return self.n_features_in_ == 3 and self.target_form in (AUTO, "velocity")

    def _training_targets(self, X: np.ndarray, V: np.ndarray, groups: np.ndarray):
        """``(F, tg, Y)``: the OD's velocities at X, the reshaping targets and the GP
        targets, rounded like the inputs (see ``_od_base.standardise``: unit changes cannot
        flip a support-point decision through the last bits of the targets)."""
        F = self.od(X)
        tg = reshaping_targets(F, V, groups, self.min_speed_)
        return F, tg, np.round(self._targets(F, tg, None, V), 9)

    def _targets(self, F: np.ndarray, tg, rotation: np.ndarray | None = None,
                 V: np.ndarray | None = None) -> np.ndarray:
        """GP targets (n, n_out): ``(p, q)`` (complex form, 2-D), ``(v / s, 1)`` (velocity
        form, 3-D; s = ``velocity_scale_``) or ``(rotation, kappa)``."""
        if self._velocity:
            return np.column_stack([V / self.velocity_scale_, np.ones(len(V))])
        kappa = np.clip(tg.kappa, self.kappa_min, self.kappa_max)
        rot = tg.rotation if rotation is None else rotation
        if not self._complex:
            return np.column_stack([rot, kappa])
        z = np.where(tg.valid, (1.0 + kappa) * np.exp(1j * rot), 1.0)  # M = z, |z| clamped
        return np.column_stack([z.real - 1.0, z.imag])

    def _velocity_from(self, Y: np.ndarray, F: np.ndarray) -> np.ndarray:
        """Velocity form: the reshaped velocity ``s g(x) + (1 - r(x)) f(x)`` from the GP
        outputs Y = (g, r) (n, 4) and the OD's velocities F (n, 3) at the same points."""
        r = np.clip(Y[:, 3], 0.0, 1.0)
        return self.velocity_scale_ * Y[:, :3] + (1.0 - r)[:, None] * F

    def evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(rotation(X), speed(X))`` from one GP evaluation (used by the Modulation)."""
        Y = self._outputs(X)
        if self._velocity:  # the rotation and speed factor that take f(x) to that velocity
            X = np.asarray(X, dtype=float)
            F = self.od(X + self.od.attractor if self.relative_to_attractor else X)
            tg = reshaping_targets(F, self._velocity_from(Y, F), None, 0.0)
            return tg.rotation, tg.kappa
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
        """Upper bound of every ``|GP output|`` at X, shape (n,): how active the map still is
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
