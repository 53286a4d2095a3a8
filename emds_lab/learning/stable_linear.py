"""Stable linear original dynamics fitted by constrained least squares."""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from emds_lab.ds import LinearDS

from ._od_base import LearnedOD, check_xy, end_points_mean
from .artifacts import require

log = logging.getLogger(__name__)

__all__ = ["StableLinearDS"]


def _project_stable(W: np.ndarray, margin: float) -> np.ndarray:
    """Nearest (Frobenius) W with symmetric part <= -margin I: clip the symmetric eigenvalues."""
    sym = 0.5 * (W + W.T)
    skew = 0.5 * (W - W.T)
    w, V = np.linalg.eigh(sym)
    return (V * np.minimum(w, -margin)) @ V.T + skew


class StableLinearDS(LearnedOD):
    """``xdot = -A (x - x*)`` with ``A + A^T`` positive definite, fitted by least squares.

    Minimises ``mean_i |xdot_i + A (x_i - x*)|^2`` subject to the smallest eigenvalue of
    ``(A + A^T) / 2`` being at least ``margin``. The constraint set is convex, so
    accelerated projected gradient (FISTA, projection = eigenvalue clipping of the
    symmetric part) reaches the global optimum. ``V(x) = |x - x*|^2`` is then a Lyapunov
    function: the fit is globally asymptotically stable at x* by construction.

    Parameters
    ----------
    attractor_init : array, shape (d,), optional
        x* used for fitting (``attractor`` is the fitted, settable one). None: the mean
        of the demonstrations' last points (``groups``), or the last row of X when no
        groups are given.
    margin : float
        Smallest allowed eigenvalue of the symmetric part of A (1/s).
    max_iter : int
    tol : float
        Stop when the relative change of A is below this.

    Attributes
    ----------
    A_ : array, shape (d, d)
    attractor_ : array, shape (d,)
    n_iter_ : int
    """

    kind = "stable_linear_ds"

    def __init__(
        self,
        attractor_init: np.ndarray | None = None,
        margin: float = 1e-3,
        max_iter: int = 5000,
        tol: float = 1e-10,
    ) -> None:
        self.attractor_init = attractor_init
        self.margin = margin
        self.max_iter = max_iter
        self.tol = tol

    def fit(self, X: np.ndarray, Xdot: np.ndarray, groups: np.ndarray | None = None):
        """Fit A.

        Parameters
        ----------
        X, Xdot : array, shape (n, d)
        groups : array, shape (n,), optional
            Demonstration id per row (used only to locate the attractor).
        """
        X, Xdot, groups = check_xy(X, Xdot, groups)
        if not self.margin > 0:
            raise ValueError(f"margin must be positive, got {self.margin}")
        self.dim = X.shape[1]
        if self.attractor_init is None:
            x_star = end_points_mean(X, groups)
        else:
            x_star = np.asarray(self.attractor_init, dtype=float).reshape(-1)
            if x_star.shape != (self.dim,):
                raise ValueError(f"attractor must have shape ({self.dim},), got {x_star.shape}")
        Z = X - x_star
        n = Z.shape[0]
        ZZ = Z.T @ Z / n
        YZ = Xdot.T @ Z / n
        step = 1.0 / max(np.linalg.eigvalsh(ZZ).max(), 1e-12)
        # W = -A; unconstrained LS start, projected.
        W = _project_stable(np.linalg.lstsq(ZZ, YZ.T, rcond=None)[0].T, self.margin)
        Y, t = W.copy(), 1.0
        it = 0
        for it in range(1, self.max_iter + 1):
            W_new = _project_stable(Y - step * (Y @ ZZ - YZ), self.margin)
            t_new = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
            Y = W_new + ((t - 1.0) / t_new) * (W_new - W)
            change = np.linalg.norm(W_new - W) / max(np.linalg.norm(W_new), 1e-12)
            W, t = W_new, t_new
            if change < self.tol:
                break
        self.A_ = -W
        self.attractor_ = x_star
        self.n_iter_ = it
        log.info("stable linear DS fitted in %d iterations", it)
        return self

    def _velocity(self, Z: np.ndarray) -> np.ndarray:
        return -Z @ self.A_.T

    def to_linear_ds(self, max_speed: float | None = None) -> LinearDS:
        """The equivalent :class:`emds_lab.ds.LinearDS`."""
        self._check_fitted()
        return LinearDS(self.A_, self.attractor_, max_speed=max_speed)

    def get_state(self) -> tuple[str, dict[str, Any], dict[str, np.ndarray]]:
        """``(kind, params, arrays)`` for :func:`~emds_lab.learning.artifacts.save_artifact`."""
        self._check_fitted()
        params = {"margin": float(self.margin), "max_iter": int(self.max_iter),
                  "tol": float(self.tol), "n_iter": int(self.n_iter_)}
        return self.kind, params, {"A": self.A_, "attractor": self.attractor_}

    @classmethod
    def from_state(cls, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> "StableLinearDS":
        """Rebuild a fitted model from :meth:`get_state` output (bit-identical)."""
        require(arrays, ["A", "attractor"], cls.kind)
        model = cls(margin=params.get("margin", 1e-3), max_iter=params.get("max_iter", 5000),
                    tol=params.get("tol", 1e-10))
        model.A_ = np.array(arrays["A"], dtype=float)
        model.dim = model.A_.shape[0]
        model.attractor_ = np.array(arrays["attractor"], dtype=float)
        model.n_iter_ = int(params.get("n_iter", 0))
        return model
