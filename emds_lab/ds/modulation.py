"""The modulation matrix ``M(x, h) = (1 + h kappa(x)) R(h phi(x) mu_R)``."""

from __future__ import annotations

import math

import numpy as np

from ._arrays import as_activation, as_points
from .locality import smoothstep, smoothstep_float
from .maps import ReshapingMap
from .rotations import rodrigues, rotate_2d, rotate_rodrigues, rotation_matrix_2d


class Modulation:
    """Full-rank modulation built from a reshaping map and an activation h in [0, 1].

    ``kappa`` is clamped to ``[kappa_min, kappa_max]`` with ``kappa_min > -1``, so the
    speed factor ``1 + h kappa`` lies in ``[1 + kappa_min, 1 + kappa_max]`` and
    ``det M = (1 + h kappa)^d > 0``: M is full rank for every x and h, which is what keeps
    the stability properties of the original dynamics (paper, section III-B).

    Parameters
    ----------
    reshaping_map : ReshapingMap
    kappa_min, kappa_max : float
        Clamp of the speed modulation; ``-1 < kappa_min <= 0 <= kappa_max``.
    identity_radius : float
        If > 0, M is forced to I within this distance of the attractor and blends back
        continuously (smoothstep) to the full modulation at twice that distance, by
        gating h. This keeps the attractor locally asymptotically stable for any map.
    relative_to_attractor : bool
        Evaluate the map at ``x - attractor`` instead of ``x``: the modulation then moves
        with the attractor (used when a task moves the attractor, e.g. to the filter mean).
    """

    def __init__(
        self,
        reshaping_map: ReshapingMap,
        kappa_min: float = -0.9,
        kappa_max: float = 10.0,
        identity_radius: float = 0.0,
        relative_to_attractor: bool = False,
    ) -> None:
        if not -1.0 < kappa_min <= 0.0:
            raise ValueError(f"kappa_min must lie in (-1, 0] so M stays full rank, got {kappa_min}")
        if kappa_max < 0.0:
            raise ValueError(f"kappa_max must be >= 0, got {kappa_max}")
        if identity_radius < 0.0:
            raise ValueError(f"identity_radius must be >= 0, got {identity_radius}")
        self.map = reshaping_map
        self.dim = reshaping_map.dim
        self.kappa_min = float(kappa_min)
        self.kappa_max = float(kappa_max)
        self.identity_radius = float(identity_radius)
        self.relative_to_attractor = bool(relative_to_attractor)

    def effective_activation(
        self, X: np.ndarray, h: np.ndarray, attractor: np.ndarray | None
    ) -> np.ndarray:
        """h gated to 0 inside the identity ball around the attractor, shape (n,)."""
        if self.identity_radius <= 0.0 or attractor is None:
            return h
        if X.shape[0] == 1:  # one point: the same operations in float arithmetic
            squares = 0.0  # np.linalg.norm(axis=1)'s sum, in its order
            for v in (X[0] - attractor).tolist():
                squares += v * v
            return np.array([float(h[0]) * smoothstep_float(math.sqrt(squares)
                                                            / self.identity_radius - 1.0)])
        r = np.linalg.norm(X - attractor, axis=1)
        return h * smoothstep(r / self.identity_radius - 1.0)

    def parameters(
        self, X: np.ndarray, h: np.ndarray, attractor: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The applied parameters: speed factor (n,), rotation (n,) or (n, 3)."""
        Xm = X - attractor if (self.relative_to_attractor and attractor is not None) else X
        h = self.effective_activation(X, h, attractor)
        evaluate = getattr(self.map, "evaluate", None)
        rot, kappa = evaluate(Xm) if evaluate else (self.map.rotation(Xm), self.map.speed(Xm))
        if X.shape[0] == 1 and rot.ndim == 2:  # one point: the same products in floats
            h1 = float(h[0])
            k1 = min(max(float(kappa[0]), self.kappa_min), self.kappa_max)
            return np.array([1.0 + h1 * k1]), np.array([[h1 * r for r in rot[0].tolist()]])
        kappa = np.minimum(np.maximum(kappa, self.kappa_min), self.kappa_max)  # np.clip
        rot = h * rot if rot.ndim == 1 else h[:, None] * rot
        return 1.0 + h * kappa, rot

    def matrix(
        self, x: np.ndarray, h: np.ndarray | float, attractor: np.ndarray | None = None
    ) -> np.ndarray:
        """M(x, h).

        Parameters
        ----------
        x : array, shape (n, d) or (d,)
        h : float or array, shape (n,)
            Activation in [0, 1].
        attractor : array, shape (d,), optional

        Returns
        -------
        M : array, shape (n, d, d), or (d, d) for a single point.
        """
        X, single = as_points(x, self.dim)
        M = self.matrix_checked(X, as_activation(h, X.shape[0]), attractor)
        return M[0] if single else M

    def matrix_checked(
        self, X: np.ndarray, H: np.ndarray, attractor: np.ndarray | None
    ) -> np.ndarray:
        """:meth:`matrix` for inputs already checked: X (n, d), H (n,) in [0, 1]."""
        speed, rot = self.parameters(X, H, attractor)
        if self.dim == 2:
            R = rotation_matrix_2d(rot)
        elif self.dim == 3:
            R = rodrigues(rot)
        else:
            R = np.broadcast_to(np.eye(self.dim), (X.shape[0], self.dim, self.dim))
        return speed[:, None, None] * R

    def apply(
        self, X: np.ndarray, H: np.ndarray, attractor: np.ndarray | None, F: np.ndarray
    ) -> np.ndarray:
        """``M(x, h) f`` for each row, without building M (the EMDS velocity's fast path).

        Same parameters as :meth:`matrix_checked`, plus F (n, d), the vectors to modulate.
        Equal to ``einsum("nij,nj->ni", matrix_checked(X, H, attractor), F)`` up to rounding.
        """
        speed, rot = self.parameters(X, H, attractor)
        if self.dim == 2:
            V = rotate_2d(rot, F)
        elif self.dim == 3:
            V = rotate_rodrigues(rot, F)
        else:
            V = F.copy()
        V *= speed[:, None]
        return V
