"""Locality functions l(x) in [0, 1] that make a modulation locally active."""

from __future__ import annotations

import math

import numpy as np


class BumpLocality:
    """Smooth compact bump with an optional plateau.

    With ``r = |x - center|``, ``q = (r - r_in) / (R - r_in)``::

        l(x) = 1                         for r <= r_in
        l(x) = exp(1 - 1 / (1 - q^2))    for r_in < r < R
        l(x) = 0                         for r >= R

    With ``inner_radius = 0`` (the default) l is infinitely differentiable; with a plateau it
    is C1. l equals 1 at the centre and is exactly 0 outside the ball of radius R, so a
    modulation weighted by it is exactly the identity there (exact locality, not asymptotic).
    The plateau is what lets the paper's Fig. 1(c) (phi_c = 90 deg) orbit instead of
    creeping inwards.

    Parameters
    ----------
    center : array, shape (d,)
    radius : float
        R, where l reaches 0.
    inner_radius : float
        r_in < R, radius of the plateau where l = 1.
    """

    def __init__(self, center: np.ndarray, radius: float, inner_radius: float = 0.0) -> None:
        self.center = np.asarray(center, dtype=float).reshape(-1)
        if not radius > 0:
            raise ValueError(f"locality radius must be positive, got {radius}")
        if not 0.0 <= inner_radius < radius:
            raise ValueError(
                f"locality inner_radius must lie in [0, radius={radius}), got {inner_radius}"
            )
        self.radius = float(radius)
        self.inner_radius = float(inner_radius)

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """Evaluate l on a batch.

        Parameters
        ----------
        X : array, shape (n, d)

        Returns
        -------
        l : array, shape (n,)
        """
        D = np.asarray(X, dtype=float) - self.center
        if D.shape[0] == 1:  # one point: the same formula in floats (numpy costs ~0.4 us an op)
            return np.array([self._one(math.sqrt(sum(v * v for v in D[0].tolist())))])
        r = np.sqrt(np.einsum("ij,ij->i", D, D))
        q = np.maximum(r - self.inner_radius, 0.0) / (self.radius - self.inner_radius)
        gap = 1.0 - q * q
        inside = gap > 0.0
        # outside the ball: exp(1 - 1/1) * 0 = 0, with no division by zero or overflow
        return np.exp(1.0 - 1.0 / np.where(inside, gap, 1.0)) * inside


    def _one(self, r: float) -> float:
        q = max(r - self.inner_radius, 0.0) / (self.radius - self.inner_radius)
        gap = 1.0 - q * q
        return math.exp(1.0 - 1.0 / gap) if gap > 0.0 else 0.0


class GaussianLocality:
    """Gaussian locality ``l(x) = exp(-r^2 / (2 sigma^2))``: smooth, only asymptotically 0."""

    def __init__(self, center: np.ndarray, sigma: float) -> None:
        self.center = np.asarray(center, dtype=float).reshape(-1)
        if not sigma > 0:
            raise ValueError(f"locality sigma must be positive, got {sigma}")
        self.sigma = float(sigma)

    def __call__(self, X: np.ndarray) -> np.ndarray:
        r2 = np.sum((np.asarray(X, dtype=float) - self.center) ** 2, axis=1)
        return np.exp(-0.5 * r2 / self.sigma**2)


def smoothstep(t: np.ndarray) -> np.ndarray:
    """C1 ramp: 0 for t <= 0, ``3t^2 - 2t^3`` on [0, 1], 1 for t >= 1."""
    t = np.minimum(np.maximum(t, 0.0), 1.0)  # np.clip, at a third of its call cost
    return t * t * (3.0 - 2.0 * t)


def smoothstep_float(t: float) -> float:
    """:func:`smoothstep` of one float: the same operations in the same order, so the same
    result bit for bit (the one-point paths of the control loop use it)."""
    t = min(max(t, 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)
