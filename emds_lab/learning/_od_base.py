"""Shared plumbing of the learners: input checks, data scales, attractor, OD protocol.

Units: every learner works internally in units of the data. The *length scale* ``L`` is the
root-mean-square distance of the points to the attractor and the *time scale* ``T = L / V``
with ``V`` the root-mean-square demonstrated speed; hyper-parameters are understood in those
units (``margin`` in 1/T, GP length scales in L), so fitting the same motion in mm or m, in
s or ms, gives the same field up to the scale.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from sklearn.base import BaseEstimator
from sklearn.exceptions import NotFittedError

__all__ = ["LearnedOD", "check_xy", "check_points", "data_scales", "end_points_mean",
           "sampling_step", "standardise"]


def _real_2d(A, name: str) -> np.ndarray:
    A = np.asarray(A)
    if np.iscomplexobj(A):
        raise ValueError(f"{name} holds complex values; expected real numbers")
    if A.dtype.kind not in "biuf":
        raise ValueError(f"{name} has dtype {A.dtype}; expected real numbers")
    return A.astype(float)


#: Largest |value| a learner accepts: the sum of squares of a million such values is finite.
MAX_ABS = 1e150


def check_xy(X, Xdot, groups=None, name_x: str = "X", name_y: str = "Xdot"):
    """Validate learner inputs once, at the public boundary.

    Checks: real, finite, 2-D (n, d) with n > d (n <= d almost always means the array is
    transposed, e.g. (2, N) instead of (N, 2)), Xdot of the same shape, not motionless,
    groups of length n. Every failure is a ``ValueError`` naming the argument.

    Returns
    -------
    X, Xdot : array, shape (n, d), float
    groups : array of int, shape (n,), or None
    """
    X = _real_2d(X, name_x)
    Xdot = _real_2d(Xdot, name_y)
    if X.ndim != 2 or X.shape[0] == 0 or X.shape[1] == 0:
        raise ValueError(f"{name_x} must have shape (n, d) with n > 0, got {X.shape}")
    n, d = X.shape
    if n <= d:
        raise ValueError(f"{name_x} has shape {X.shape}: n = {n} points in d = {d} dimensions; "
                         f"is it transposed? expected one row per point, shape (n, d), n > d")
    if Xdot.shape != X.shape:
        raise ValueError(f"{name_y} must have the shape of {name_x} {X.shape}, got {Xdot.shape}")
    for name, A in ((name_x, X), (name_y, Xdot)):
        if not np.all(np.isfinite(A)):
            row = int(np.argwhere(~np.isfinite(A))[0][0])
            raise ValueError(f"{name} must be finite; row {row} holds NaN or inf")
        if np.max(np.abs(A)) > MAX_ABS:
            row, col = (int(i) for i in np.unravel_index(np.argmax(np.abs(A)), A.shape))
            raise ValueError(f"{name}[{row}, {col}] = {A[row, col]:.3g}: values beyond "
                             f"{MAX_ABS:.0e} overflow the learners' squared distances; "
                             "rescale the data (any length and time unit gives the same field)")
    if not np.any(Xdot != 0.0):
        raise ValueError(f"{name_y} is zero everywhere: motionless demonstrations carry no "
                         "dynamics")
    if np.all(np.ptp(X, axis=0) == 0.0):
        raise ValueError(f"{name_x}: every point is the same: motionless demonstrations carry "
                         "no dynamics")
    if groups is not None:
        groups = np.asarray(groups).reshape(-1)
        if groups.shape[0] != n:
            raise ValueError(f"groups must have shape ({n},), got {groups.shape}")
    return X, Xdot, groups


def check_points(X, dim: int, name: str = "X") -> np.ndarray:
    """Query points (n, dim), real and finite."""
    X = _real_2d(X, name)
    if X.ndim != 2 or X.shape[1] != dim:
        raise ValueError(f"{name} must have shape (n, {dim}), got {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError(f"{name} must be finite (found NaN or inf)")
    return X


def data_scales(Z: np.ndarray, Y: np.ndarray) -> tuple[float, float]:
    """``(L, T)``: RMS distance of the centred points Z to 0 and ``L / (RMS speed of Y)``."""
    L = float(np.sqrt(np.mean(np.sum(Z * Z, axis=1))))
    V = float(np.sqrt(np.mean(np.sum(Y * Y, axis=1))))
    if not (L > 0 and V > 0):
        raise ValueError("X all at the attractor or Xdot all zero: no scale to learn from")
    return L, L / V


def standardise(A: np.ndarray, scale: float) -> np.ndarray:
    """``A / scale`` rounded to 1e-9: a change of unit only changes the last bits of A / scale,
    and a non-convex optimiser can amplify those; after rounding the inputs are identical
    (except for values within 1e-16 of a rounding boundary)."""
    return np.round(A / scale, 9)


def unit_free(x: float, digits: int = 12) -> float:
    """A unit-free scalar (a ratio of the data's scales) rounded to ``digits`` significant
    digits, for the same reason as :func:`standardise`: the same data in mm and in m give
    ratios that differ in the last bits (measured: 0.29999999999999993 against 0.3), and
    L-BFGS-B carried that into fits 3 % apart on LASA's S shape."""
    return float(f"{float(x):.{digits}g}")


def sampling_step(X: np.ndarray, Xdot: np.ndarray, groups: np.ndarray | None) -> float | None:
    """Median ``|x_{i+1} - x_i| / |xdot_i|`` along each demonstration (the demos' dt), or None.

    Rows of one group are taken to be consecutive samples; without groups nothing is known.
    """
    if groups is None:
        return None
    same = groups[1:] == groups[:-1]
    step = np.linalg.norm(np.diff(X, axis=0), axis=1)[same]
    speed = np.linalg.norm(Xdot[:-1], axis=1)[same]
    ok = speed > 1e-3 * max(float(np.median(speed)) if speed.size else 0.0, 1e-300)
    return float(np.median(step[ok] / speed[ok])) if np.any(ok) else None


def end_points_mean(X: np.ndarray, groups: np.ndarray | None) -> np.ndarray:
    """Mean of the last point of each demonstration (the last row of X without groups)."""
    if groups is None:
        return X[-1].copy()
    ends = [X[np.flatnonzero(groups == g)[-1]] for g in dict.fromkeys(groups.tolist())]
    return np.mean(ends, axis=0)


def attractor_from(attractor_init, X: np.ndarray, groups: np.ndarray | None) -> np.ndarray:
    """x*: ``attractor_init`` checked, or the mean of the demonstrations' last points."""
    if attractor_init is None:
        return end_points_mean(X, groups)
    x_star = np.asarray(attractor_init, dtype=float).reshape(-1)
    if x_star.shape != (X.shape[1],) or not np.all(np.isfinite(x_star)):
        raise ValueError(f"attractor_init must be finite with shape ({X.shape[1]},), got "
                         f"{np.asarray(attractor_init).tolist()}")
    return x_star


class LearnedOD(BaseEstimator, ABC):
    """Base of learned original dynamics (scikit-learn estimator + OD protocol).

    ``fit(X, y, groups=None)`` takes positions X (n, d) and velocities y (n, d): a
    multi-output regressor from position to velocity. Subclasses implement
    ``_velocity(Z)`` on attractor-centred points ``Z = X - x*`` (n, d). After ``fit``,
    ``n_features_in_`` (= ``dim``) and a settable ``attractor`` exist and ``model(x)``
    works on (d,) or (n, d), so the model is an ``OriginalDynamics``. Moving the attractor
    translates the whole learned field.
    """

    @abstractmethod
    def _velocity(self, Z: np.ndarray) -> np.ndarray:
        """Velocity at attractor-centred points Z (n, d)."""

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.estimator_type = "regressor"
        tags.target_tags.required = True
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = False
        return tags

    @property
    def dim(self) -> int:
        self._check_fitted()
        return int(self.n_features_in_)

    @property
    def attractor(self) -> np.ndarray:
        self._check_fitted()
        return self.attractor_

    @attractor.setter
    def attractor(self, value: np.ndarray) -> None:
        self._check_fitted()
        value = np.asarray(value, dtype=float).reshape(-1)
        if value.shape != (self.dim,) or not np.all(np.isfinite(value)):
            raise ValueError(f"attractor must be finite with shape ({self.dim},), got "
                             f"{value.tolist()}")
        self.attractor_ = value

    def _check_fitted(self) -> None:
        # what check_is_fitted(self, "attractor_") checks, without its cost (this runs on
        # every velocity query)
        if "attractor_" not in self.__dict__:
            raise NotFittedError(f"{type(self).__name__} is not fitted: call fit(X, y) first "
                                 "or load an artifact")

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Velocities of the learned field.

        Parameters
        ----------
        X : array, shape (n, d)

        Returns
        -------
        Xdot : array, shape (n, d)
        """
        self._check_fitted()
        return self._velocity(check_points(X, self.dim) - self.attractor_)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:
            return self.predict(x[None, :])[0]
        return self.predict(x)
