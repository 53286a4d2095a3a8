"""Shared plumbing of learned original dynamics: input checks, attractor, OD protocol."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


def check_xy(X: np.ndarray, Xdot: np.ndarray, groups: np.ndarray | None = None):
    """Validate learner inputs once, at the boundary.

    Returns
    -------
    X, Xdot : array, shape (n, d), float
    groups : array of int, shape (n,), or None
    """
    X = np.asarray(X, dtype=float)
    Xdot = np.asarray(Xdot, dtype=float)
    if X.ndim != 2 or X.shape[0] == 0:
        raise ValueError(f"X must have shape (n, d) with n > 0, got {X.shape}")
    if Xdot.shape != X.shape:
        raise ValueError(f"Xdot must have the shape of X {X.shape}, got {Xdot.shape}")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Xdot))):
        raise ValueError("X and Xdot must be finite (found NaN or inf)")
    if groups is not None:
        groups = np.asarray(groups).reshape(-1)
        if groups.shape[0] != X.shape[0]:
            raise ValueError(f"groups must have shape ({X.shape[0]},), got {groups.shape}")
    return X, Xdot, groups


def end_points_mean(X: np.ndarray, groups: np.ndarray | None) -> np.ndarray:
    """Mean of the last point of each demonstration (the last row of X without groups)."""
    if groups is None:
        return X[-1].copy()
    ends = [X[np.flatnonzero(groups == g)[-1]] for g in dict.fromkeys(groups.tolist())]
    return np.mean(ends, axis=0)


class LearnedOD(ABC):
    """Base of learned original dynamics (sklearn estimator + OD protocol).

    Subclasses implement ``_velocity(Z)`` on attractor-centred points ``Z = X - x*``
    (shape (n, d)). After ``fit``, ``dim`` and a settable ``attractor`` exist and
    ``model(x)`` works on (d,) or (n, d), so the model is an ``OriginalDynamics``.
    Moving the attractor translates the whole learned field.
    """

    @abstractmethod
    def _velocity(self, Z: np.ndarray) -> np.ndarray:
        """Velocity at attractor-centred points Z (n, d)."""

    @property
    def attractor(self) -> np.ndarray:
        self._check_fitted()
        return self.attractor_

    @attractor.setter
    def attractor(self, value: np.ndarray) -> None:
        self._check_fitted()
        value = np.asarray(value, dtype=float).reshape(-1)
        if value.shape != (self.dim,):
            raise ValueError(f"attractor must have shape ({self.dim},), got {value.shape}")
        self.attractor_ = value

    def _check_fitted(self) -> None:
        if not hasattr(self, "attractor_"):
            raise RuntimeError(f"{type(self).__name__} is not fitted: call fit(X, Xdot) first")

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
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.dim:
            raise ValueError(f"X must have shape (n, {self.dim}), got {X.shape}")
        return self._velocity(X - self.attractor_)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:
            return self.predict(x[None, :])[0]
        return self.predict(x)
