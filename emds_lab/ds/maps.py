"""Reshaping maps: the state-dependent rotation phi(x) mu_R and speed scaling kappa(x).

A reshaping map is anything with ``dim``, ``rotation(X)`` and ``speed(X)``. The programmed
map of the paper's section III-D lives here; GP-MDS (learned from demonstrations) lives in
:mod:`emds_lab.learning` and plugs into :class:`~emds_lab.ds.modulation.Modulation` the same way.
"""

from __future__ import annotations

from typing import Callable, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class ReshapingMap(Protocol):
    """State-dependent modulation parameters.

    ``rotation(X)`` with X of shape (n, d) returns the signed angle phi(x), shape (n,), when
    d = 2, or the rotation vector phi(x) mu_R(x), shape (n, 3), when d = 3.
    ``speed(X)`` returns kappa(x), shape (n,) (unclamped: the Modulation clamps it).
    A map may also define ``evaluate(X) -> (rotation, speed)`` to share work between the
    two; :class:`~emds_lab.ds.modulation.Modulation` uses it when present.
    """

    dim: int

    def rotation(self, X: np.ndarray) -> np.ndarray: ...

    def speed(self, X: np.ndarray) -> np.ndarray: ...


class ProgrammedMap:
    """The paper's programmed maps: ``phi(x) = l(x) phi_c`` and ``kappa(x) = l(x) (k - 1)``.

    Parameters
    ----------
    dim : int
        State dimension. Rotation needs d = 2 or d = 3; other dimensions allow speed only.
    phi_c : float
        Largest rotation angle in radians, reached where l(x) = 1.
    speed_factor : float
        k, the speed scaling factor reached where l(x) = 1 (1 = no scaling).
    locality : callable, (n, d) -> (n,)
        l(x) in [0, 1], e.g. :class:`~emds_lab.ds.locality.BumpLocality`.
    axis : array, shape (3,), optional
        Rotation axis mu_R for d = 3 (normalised here). Required when d = 3 and phi_c != 0.
    """

    def __init__(
        self,
        dim: int,
        phi_c: float,
        locality: Callable[[np.ndarray], np.ndarray],
        speed_factor: float = 1.0,
        axis: np.ndarray | None = None,
    ) -> None:
        self.dim = int(dim)
        self.phi_c = float(phi_c)
        self.speed_factor = float(speed_factor)
        self.locality = locality
        if not -np.pi <= self.phi_c <= np.pi:
            raise ValueError(f"phi_c must lie in [-pi, pi], got {phi_c}")
        if self.speed_factor <= 0:
            raise ValueError(f"speed_factor must be positive, got {speed_factor}")
        self.axis = None
        if self.dim == 3:
            if axis is None:
                if self.phi_c != 0.0:
                    raise ValueError("a 3-D rotation needs an axis mu_R (modulation.axis)")
                axis = np.array([0.0, 0.0, 1.0])
            axis = np.asarray(axis, dtype=float).reshape(3)
            norm = np.linalg.norm(axis)
            if norm < 1e-12:
                raise ValueError(f"rotation axis must be non-zero, got {axis}")
            self.axis = axis / norm
        elif self.dim != 2 and self.phi_c != 0.0:
            raise ValueError(f"rotation needs dim 2 or 3, got dim {self.dim} with phi_c={phi_c}")

    def rotation(self, X: np.ndarray) -> np.ndarray:
        angle = self.locality(X) * self.phi_c
        if self.dim == 3:
            return angle[:, None] * self.axis
        return angle

    def speed(self, X: np.ndarray) -> np.ndarray:
        return self.locality(X) * (self.speed_factor - 1.0)

    def evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rotation(X), speed(X)) with the locality evaluated once."""
        l = self.locality(X)  # noqa: E741
        angle = l * self.phi_c
        rot = angle[:, None] * self.axis if self.dim == 3 else angle
        return rot, l * (self.speed_factor - 1.0)


class IdentityMap:
    """No reshaping: M = I everywhere (the original dynamics alone)."""

    def __init__(self, dim: int) -> None:
        self.dim = int(dim)

    def rotation(self, X: np.ndarray) -> np.ndarray:
        n = np.shape(X)[0]
        return np.zeros((n, 3)) if self.dim == 3 else np.zeros(n)

    def speed(self, X: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(X)[0])
