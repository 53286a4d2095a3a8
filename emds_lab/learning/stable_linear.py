"""Stable linear original dynamics fitted by constrained least squares."""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from emds_lab.ds import LinearDS

from ._od_base import LearnedOD, attractor_from, check_xy, data_scales
from .artifacts import ArtifactError, check_param, check_shape

log = logging.getLogger(__name__)

__all__ = ["StableLinearDS"]


def _project_stable(W: np.ndarray, margin: float) -> np.ndarray:
    """Nearest (Frobenius) W with symmetric part <= -margin I: clip the symmetric eigenvalues."""
    sym = 0.5 * (W + W.T)
    skew = 0.5 * (W - W.T)
    w, V = np.linalg.eigh(sym)
    return (V * np.minimum(w, -margin)) @ V.T + skew


AUTO_MARGIN = 0.3  # default contraction margin, in units of 1 / T (T: the data time scale)


def resolve_margin(margin, T: float, auto: float = AUTO_MARGIN) -> float:
    """``margin`` in 1/s: ``"auto"`` gives ``auto / T``; a number must be positive."""
    if isinstance(margin, str):
        if margin != "auto":
            raise ValueError(f"margin must be a positive number or 'auto', got {margin!r}")
        return auto / T
    if isinstance(margin, bool) or not (np.isfinite(margin) and margin > 0):
        raise ValueError(f"margin must be a positive number or 'auto', got {margin!r}")
    return float(margin)


class StableLinearDS(LearnedOD):
    """``xdot = -A (x - x*)`` with ``A + A^T`` positive definite, fitted by least squares.

    Minimises ``mean_i |xdot_i + A (x_i - x*)|^2`` subject to the smallest eigenvalue of
    ``(A + A^T) / 2`` being at least ``margin``. The constraint set is convex, so
    accelerated projected gradient (FISTA, projection = eigenvalue clipping of the
    symmetric part) reaches the global optimum. ``V(x) = |x - x*|^2`` is then a Lyapunov
    function with ``dV/dt <= -2 margin V``: globally exponentially stable at x* by
    construction. The problem is solved in the data's units (see :mod:`._od_base`), so
    the fit does not depend on the length or time unit of the data.

    Parameters
    ----------
    attractor_init : array, shape (d,), optional
        x* used for fitting (``attractor`` is the fitted, settable one). None: the mean
        of the demonstrations' last points (``groups``), or the last row of X when no
        groups are given.
    margin : float or "auto"
        Smallest allowed eigenvalue of the symmetric part of A (1/s). ``"auto"``:
        ``0.3 / T`` with T the data time scale (RMS distance to x* over RMS speed).
    max_iter : int
    tol : float
        Stop when the relative change of A is below this.

    Attributes
    ----------
    A_ : array, shape (d, d)
    attractor_ : array, shape (d,)
    margin_ : float
        The margin used (1/s).
    length_scale_, time_scale_ : float
        The data scales L and T (see :mod:`._od_base`).
    n_iter_ : int
    n_features_in_ : int
    """

    kind = "stable_linear_ds"

    def __init__(
        self,
        attractor_init: np.ndarray | None = None,
        margin: float | str = "auto",
        max_iter: int = 5000,
        tol: float = 1e-10,
    ) -> None:
        self.attractor_init = attractor_init
        self.margin = margin
        self.max_iter = max_iter
        self.tol = tol

    def fit(self, X: np.ndarray, y: np.ndarray, groups: np.ndarray | None = None):
        """Fit A.

        Parameters
        ----------
        X : array, shape (n, d)
            Positions.
        y : array, shape (n, d)
            Velocities at X.
        groups : array, shape (n,), optional
            Demonstration id per row (used only to locate the attractor).
        """
        X, Xdot, groups = check_xy(X, y, groups, name_y="y")
        x_star = attractor_from(self.attractor_init, X, groups)
        Z = X - x_star
        L, T = data_scales(Z, Xdot)
        margin = resolve_margin(self.margin, T)
        Zs, Ys = Z / L, Xdot * (T / L)  # standardised: unit RMS distance and speed
        n = Zs.shape[0]
        ZZ = Zs.T @ Zs / n
        YZ = Ys.T @ Zs / n
        step = 1.0 / max(np.linalg.eigvalsh(ZZ).max(), 1e-12)
        m_std = margin * T
        # W = -A T; unconstrained LS start, projected.
        W = _project_stable(np.linalg.lstsq(ZZ, YZ.T, rcond=None)[0].T, m_std)
        Yk, t = W.copy(), 1.0
        it = 0
        for it in range(1, int(self.max_iter) + 1):
            W_new = _project_stable(Yk - step * (Yk @ ZZ - YZ), m_std)
            t_new = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
            Yk = W_new + ((t - 1.0) / t_new) * (W_new - W)
            change = np.linalg.norm(W_new - W) / max(np.linalg.norm(W_new), 1e-12)
            W, t = W_new, t_new
            if change < self.tol:
                break
        self.A_ = -W / T
        self.attractor_ = x_star
        self.margin_ = margin
        self.length_scale_, self.time_scale_ = L, T
        self.n_iter_ = it
        self.n_features_in_ = X.shape[1]
        log.info("stable linear DS fitted in %d iterations (margin %.3g 1/s)", it, margin)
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
        params = {"margin": self.margin if isinstance(self.margin, str) else float(self.margin),
                  "margin_fitted": float(self.margin_), "max_iter": int(self.max_iter),
                  "tol": float(self.tol), "n_iter": int(self.n_iter_),
                  "length_scale": float(self.length_scale_),
                  "time_scale": float(self.time_scale_)}
        return self.kind, params, {"A": self.A_, "attractor": self.attractor_}

    @classmethod
    def from_state(cls, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> "StableLinearDS":
        """Rebuild a fitted model from :meth:`get_state` output (bit-identical), validated:
        finite arrays of consistent shapes and ``A + A^T`` positive definite."""
        where = cls.kind
        A = check_shape(arrays, "A", (None, None), where)
        d = A.shape[0]
        A = check_shape(arrays, "A", (d, d), where)
        check_shape(arrays, "attractor", (d,), where)
        low = float(np.linalg.eigvalsh(0.5 * (A + A.T)).min())
        if not low > 0:
            raise ArtifactError(f"{where}: array 'A' is not stable: the symmetric part of A "
                                f"has eigenvalue {low:.3g}, expected > 0 (xdot = -A (x - x*))",
                                None, "A")
        margin = params.get("margin", "auto")
        if not isinstance(margin, str):
            margin = check_param(params, "margin", where)
        model = cls(margin=margin, max_iter=int(check_param(params, "max_iter", where, 5000)),
                    tol=check_param(params, "tol", where, 1e-10))
        model.A_ = np.array(arrays["A"], dtype=float)
        model.n_features_in_ = d
        model.attractor_ = np.array(arrays["attractor"], dtype=float)
        model.margin_ = float(check_param(params, "margin_fitted", where, low))
        model.length_scale_ = check_param(params, "length_scale", where, 1.0)
        model.time_scale_ = check_param(params, "time_scale", where, 1.0)
        model.n_iter_ = int(params.get("n_iter", 0))
        return model
