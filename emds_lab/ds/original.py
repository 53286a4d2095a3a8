"""Original dynamics f(x): the stable DS that the modulation reshapes."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ._arrays import as_points


@runtime_checkable
class OriginalDynamics(Protocol):
    """A stable DS ``xdot = f(x)`` with a single attractor.

    ``__call__`` takes one point (d,) and returns (d,), or a batch (n, d) and returns (n, d).
    ``attractor`` is settable: tasks move it (e.g. to the particle filter's mean).
    """

    dim: int
    attractor: np.ndarray

    def __call__(self, x: np.ndarray) -> np.ndarray: ...


def cap_speed(V: np.ndarray, max_speed: float | None) -> np.ndarray:
    """Scale rows of V (n, d) whose norm exceeds ``max_speed`` down to it (continuous in V)."""
    if max_speed is None:
        return V
    speed = np.linalg.norm(V, axis=1, keepdims=True)
    scale = np.minimum(1.0, max_speed / np.maximum(speed, 1e-300))
    return V * scale


class LinearDS:
    """Linear original dynamics ``xdot = -A (x - x*)``, optionally speed-capped.

    Globally asymptotically stable at x* when the symmetric part of A is positive
    definite (checked at construction unless ``check_stable=False``).

    Parameters
    ----------
    A : array, shape (d, d)
    attractor : array, shape (d,)
    max_speed : float, optional
        Velocities longer than this are scaled down to it.
    """

    def __init__(
        self,
        A: np.ndarray,
        attractor: np.ndarray,
        max_speed: float | None = None,
        check_stable: bool = True,
    ) -> None:
        self.A = np.atleast_2d(np.asarray(A, dtype=float))
        d = self.A.shape[0]
        if self.A.shape != (d, d):
            raise ValueError(f"A must be square (d, d), got shape {self.A.shape}")
        self.dim = d
        self.attractor = attractor
        if max_speed is not None and max_speed <= 0:
            raise ValueError(f"max_speed must be positive or None, got {max_speed}")
        self.max_speed = max_speed
        if check_stable:
            sym_eigs = np.linalg.eigvalsh(0.5 * (self.A + self.A.T))
            if sym_eigs.min() <= 0:
                raise ValueError(
                    "A's symmetric part must be positive definite for -A(x - x*) to be "
                    f"globally asymptotically stable; its eigenvalues are {sym_eigs}"
                )

    @property
    def attractor(self) -> np.ndarray:
        return self._attractor

    @attractor.setter
    def attractor(self, value: np.ndarray) -> None:
        value = np.asarray(value, dtype=float).reshape(-1)
        if value.shape != (self.dim,):
            raise ValueError(f"attractor must have shape ({self.dim},), got {value.shape}")
        self._attractor = value

    def __call__(self, x: np.ndarray) -> np.ndarray:
        X, single = as_points(x, self.dim)
        V = cap_speed(-(X - self._attractor) @ self.A.T, self.max_speed)
        return V[0] if single else V
