"""GP-MDS: the LMDS reshaping learned from demonstrations (Kronander et al., 2015).

A :class:`GPMDS` is a reshaping map (``dim``, ``rotation(X)``, ``speed(X)``) built on a
given original dynamics f. It plugs into :class:`emds_lab.ds.Modulation` exactly where
the programmed map does; the Modulation clamps kappa to ``[kappa_min, kappa_max]``
(kappa_min > -1), so ``det M = (1 + h kappa)^d > 0``: M stays full rank.

Learning: for each demonstration point the targets of :mod:`.targets` (signed angle in
2-D, rotation vector in 3-D, speed kappa clamped to the Modulation's range) are
regressed by independent zero-mean GPs with a squared-exponential kernel (one per
output: angle and kappa in 2-D, the three rotation-vector components and kappa in
3-D). The GPs share the support set and the hyper-parameters (from the constructor),
so one Cholesky factor serves them all.

Sparse selection: points are visited in demonstration order and one joins the support
set only if the current model mispredicts it: relative speed error
``|kappa_pred - kappa| / (1 + kappa)`` above ``speed_threshold``, or angle error above
``angle_threshold`` rad (2-D: difference of the unwrapped angles; 3-D: angle between
the predicted and the demonstrated direction).

Incremental: :meth:`partial_fit` adds new demonstrations to a fitted model. Only the
new points are considered, each accepted point extends the Cholesky factor by one row
(O(n^2)); nothing is refitted and no hyper-parameter is re-optimised. In 2-D, each new
demonstration's unwrapped angles are shifted by a multiple of 2 pi to match the model
at its first point, so a new demonstration cannot contradict the model by a full turn.

Locally active: a zero-mean GP returns to 0 far from its support points, so M -> I
there. This is asymptotic: ``|output(x)| <= signal_std^2 sum_i |alpha_i|
exp(-r_i^2 / (2 length_scale^2))`` (see :meth:`influence_bound`), so the modulation
decays like a Gaussian of the distance to the data.
"""

from __future__ import annotations

import logging
from typing import Any, Callable

import numpy as np
from threadpoolctl import threadpool_limits

from emds_lab.ds import EMDS, Modulation, rodrigues

from .gp import IncrementalGP
from .targets import reshaping_targets

log = logging.getLogger(__name__)

__all__ = ["GPMDS"]


class GPMDS:
    """Learned reshaping map (GP-MDS) on top of an original dynamics.

    Parameters
    ----------
    od : OriginalDynamics
        f(x), shape (n, d) -> (n, d), d = 2 or 3.
    length_scale, signal_std, noise_std : float
        Squared-exponential kernel hyper-parameters (shared by all outputs).
    speed_threshold : float
        Relative speed error above which a point joins the model.
    angle_threshold : float
        Angle error (rad) above which a point joins the model.
    min_speed : float
        Points with ``|f(x)|`` or ``|xdot|`` below this are skipped (no direction).
    kappa_min, kappa_max : float
        Clamp of kappa, applied to the targets and by the Modulation.
    max_support : int, optional
        Stop adding points once the support set has this size.
    relative_to_attractor : bool
        Learn on ``x - od.attractor``: the learned reshaping then moves with the attractor.

    Attributes
    ----------
    gp_ : IncrementalGP
    dim : int
    n_seen_ : int
        Points considered so far; ``n_skipped_`` of them had no direction.
    """

    kind = "gp_mds"

    def __init__(
        self,
        od: Callable[[np.ndarray], np.ndarray],
        length_scale: float = 0.1,
        signal_std: float = 1.0,
        noise_std: float = 0.1,
        speed_threshold: float = 0.3,
        angle_threshold: float = 0.3,
        min_speed: float = 1e-3,
        kappa_min: float = -0.9,
        kappa_max: float = 10.0,
        max_support: int | None = None,
        relative_to_attractor: bool = False,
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
        self.dim = int(od.dim)

    # -- learning ---------------------------------------------------------------------
    def fit(self, X: np.ndarray, Xdot: np.ndarray, groups: np.ndarray | None = None) -> "GPMDS":
        """Learn the reshaping from scratch.

        Parameters
        ----------
        X, Xdot : array, shape (n, d)
            Stacked demonstration points and velocities.
        groups : array, shape (n,), optional
            Demonstration id per row (angles are unwrapped along each demonstration;
            without groups all rows are one demonstration).
        """
        if self.dim not in (2, 3):
            raise ValueError(f"GP-MDS needs d = 2 or 3, got d = {self.dim}")
        if not -1.0 < self.kappa_min <= 0.0 <= self.kappa_max:
            raise ValueError(
                f"need -1 < kappa_min <= 0 <= kappa_max, got {self.kappa_min}, {self.kappa_max}"
            )
        n_out = 2 if self.dim == 2 else 4
        self.gp_ = IncrementalGP(self.length_scale, self.signal_std, self.noise_std, n_out,
                                 self.dim)
        self.n_seen_ = 0
        self.n_skipped_ = 0
        return self.partial_fit(X, Xdot, groups)

    def partial_fit(
        self, X: np.ndarray, Xdot: np.ndarray, groups: np.ndarray | None = None
    ) -> "GPMDS":
        """Add demonstrations to the model without refitting (see the module docstring)."""
        if not hasattr(self, "gp_"):
            return self.fit(X, Xdot, groups)
        X = np.asarray(X, dtype=float)
        Xdot = np.asarray(Xdot, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.dim or Xdot.shape != X.shape:
            raise ValueError(
                f"X and Xdot must both have shape (n, {self.dim}), got {X.shape} and {Xdot.shape}"
            )
        if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Xdot))):
            raise ValueError("X and Xdot must be finite (found NaN or inf)")
        groups = np.zeros(len(X), int) if groups is None else np.asarray(groups).reshape(-1)
        if groups.shape[0] != X.shape[0]:
            raise ValueError(f"groups must have shape ({X.shape[0]},), got {groups.shape}")
        n_before = self.gp_.n_support
        # Point-by-point selection is many small O(n^2) solves: one BLAS thread is faster.
        with threadpool_limits(limits=1, user_api="blas"):
            for g in dict.fromkeys(groups.tolist()):
                idx = np.flatnonzero(groups == g)
                self._add_demonstration(X[idx], Xdot[idx])
        log.info("GP-MDS: %d support points (+%d) after %d points seen, %d skipped",
                 self.gp_.n_support, self.gp_.n_support - n_before, self.n_seen_,
                 self.n_skipped_)
        return self

    def _inputs(self, X: np.ndarray) -> np.ndarray:
        return X - self.od.attractor if self.relative_to_attractor else X

    def _add_demonstration(self, X: np.ndarray, V: np.ndarray) -> None:
        F = self.od(X)
        tg = reshaping_targets(F, V, None, self.min_speed)
        Xin = self._inputs(X)
        self.n_seen_ += len(X)
        self.n_skipped_ += int(np.sum(~tg.valid))
        kappa = np.clip(tg.kappa, self.kappa_min, self.kappa_max)
        rot = tg.rotation
        valid = np.flatnonzero(tg.valid)
        if valid.size == 0:
            return
        if self.dim == 2:  # put the unwrapped angles on the model's branch
            first = valid[0]
            pred = self.gp_.predict(Xin[first : first + 1])[0, 0]
            rot = rot + 2.0 * np.pi * np.round((pred - rot[first]) / (2.0 * np.pi))
        Y = np.column_stack([rot, kappa])
        Fh = F / np.maximum(np.linalg.norm(F, axis=1, keepdims=True), 1e-300)
        Vh = V / np.maximum(np.linalg.norm(V, axis=1, keepdims=True), 1e-300)
        for i in valid:
            if self.max_support is not None and self.gp_.n_support >= self.max_support:
                return
            pred = self.gp_.predict(Xin[i : i + 1])[0]
            if self._mispredicted(pred, Y[i], Fh[i], Vh[i]):
                self.gp_.add(Xin[i], Y[i])

    def _mispredicted(self, pred: np.ndarray, y: np.ndarray, f_hat: np.ndarray,
                      v_hat: np.ndarray) -> bool:
        k_pred = np.clip(pred[-1], self.kappa_min, self.kappa_max)
        if abs(k_pred - y[-1]) / (1.0 + y[-1]) > self.speed_threshold:
            return True
        if self.dim == 2:
            return abs(pred[0] - y[0]) > self.angle_threshold
        d = rodrigues(pred[None, :3])[0] @ f_hat
        return float(np.arccos(np.clip(d @ v_hat, -1.0, 1.0))) > self.angle_threshold

    # -- the reshaping-map protocol -----------------------------------------------------
    def _outputs(self, X: np.ndarray) -> np.ndarray:
        if not hasattr(self, "gp_"):
            raise RuntimeError("GPMDS is not fitted: call fit(X, Xdot) or load an artifact")
        return self.gp_.predict(np.asarray(X, dtype=float))

    def evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(rotation(X), speed(X))`` from one GP evaluation (used by the Modulation)."""
        Y = self._outputs(X)
        return (Y[:, 0] if self.dim == 2 else Y[:, :3]), Y[:, -1]

    def rotation(self, X: np.ndarray) -> np.ndarray:
        """phi(x), shape (n,), for d = 2; rotation vector phi mu_R, shape (n, 3), for d = 3."""
        return self.evaluate(X)[0]

    def speed(self, X: np.ndarray) -> np.ndarray:
        """kappa(x), shape (n,), unclamped GP mean (the Modulation clamps it)."""
        return self.evaluate(X)[1]

    def std(self, X: np.ndarray) -> np.ndarray:
        """Posterior std of the latent GPs (shared by all outputs), shape (n,)."""
        return self.gp_.predict(np.asarray(X, dtype=float), return_std=True)[1]

    def influence_bound(self, X: np.ndarray) -> np.ndarray:
        """Upper bound of every |GP output| at X, shape (n,): how active the map still is.

        ``signal_std^2 * sum_i max_j |alpha_ij| exp(-|x - x_i|^2 / (2 length_scale^2))``.
        """
        A = np.max(np.abs(self.gp_.alpha_), axis=1)
        return self.gp_.kernel(np.asarray(X, dtype=float), self.gp_.X_) @ A

    @property
    def n_support_(self) -> int:
        return self.gp_.n_support

    @property
    def support_(self) -> np.ndarray:
        """Support points, shape (n_support, d) (attractor-centred if relative)."""
        return self.gp_.X_

    # -- use as a DS ---------------------------------------------------------------------
    def modulation(self, identity_radius: float = 0.0) -> Modulation:
        """The :class:`emds_lab.ds.Modulation` using this map with its kappa clamp."""
        return Modulation(self, kappa_min=self.kappa_min, kappa_max=self.kappa_max,
                          identity_radius=identity_radius,
                          relative_to_attractor=self.relative_to_attractor)

    def as_emds(self, activation=None, identity_radius: float = 0.0) -> EMDS:
        """EMDS ``M(x, h_s(s)) f(x)`` with this reshaping (LMDS when activation is None)."""
        return EMDS(self.od, self.modulation(identity_radius), activation)

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Reshaped velocities at full activation (LMDS), shape (n, d)."""
        X = np.asarray(X, dtype=float)
        return self.as_emds().velocity_at_h(X, 1.0)

    # -- artifacts -------------------------------------------------------------------------
    def hyperparameters(self) -> dict[str, Any]:
        """Constructor arguments except ``od`` (JSON values)."""
        return {
            "length_scale": float(self.length_scale), "signal_std": float(self.signal_std),
            "noise_std": float(self.noise_std), "speed_threshold": float(self.speed_threshold),
            "angle_threshold": float(self.angle_threshold), "min_speed": float(self.min_speed),
            "kappa_min": float(self.kappa_min), "kappa_max": float(self.kappa_max),
            "max_support": None if self.max_support is None else int(self.max_support),
            "relative_to_attractor": bool(self.relative_to_attractor),
        }

    def get_state(self) -> tuple[str, dict[str, Any], dict[str, np.ndarray]]:
        """``(kind, params, arrays)`` without the OD (the registry nests the OD)."""
        if not hasattr(self, "gp_"):
            raise RuntimeError("GPMDS is not fitted")
        gp_params, gp_arrays = self.gp_.get_state()
        params = self.hyperparameters()
        params.update({"gp": gp_params, "n_seen": self.n_seen_, "n_skipped": self.n_skipped_})
        return self.kind, params, {f"gp.{k}": v for k, v in gp_arrays.items()}

    @classmethod
    def from_state(cls, od, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> "GPMDS":
        """Rebuild on ``od`` from :meth:`get_state` output (bit-identical predictions)."""
        hp = {k: params[k] for k in cls(od).hyperparameters() if k in params}
        model = cls(od, **hp)
        gp_arrays = {k[3:]: v for k, v in arrays.items() if k.startswith("gp.")}
        model.gp_ = IncrementalGP.from_state(params["gp"], gp_arrays, where=cls.kind)
        model.n_seen_ = int(params.get("n_seen", 0))
        model.n_skipped_ = int(params.get("n_skipped", 0))
        return model
