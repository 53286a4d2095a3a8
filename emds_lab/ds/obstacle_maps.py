"""Programmed dynamics of Experiment 2 (reaching through obstacles), pure numpy.

:class:`OverObstacleMap` (Exp. 2a)
    A 3-D reshaping map that turns the straight reaching velocity up and back until a safe
    altitude, then forward: with h = 1 the reach goes *over* the obstacles while still
    converging to the target. It rotates about the horizontal axis ``w = u x z``
    perpendicular to the path direction ``u`` (a positive angle turns ``u`` towards +z).
    Its locality is 1 along the path and exactly 0 near the target (and far to the side),
    so the target stays asymptotically stable for every h.

:class:`DeflectedLinearDS` (Exp. 2b)
    Linear reaching whose velocity is turned about the vertical by ``angle * l(x)`` in a
    central region: with the modulation ``R_z(2 alpha l(x))`` on top
    (:class:`~emds_lab.ds.maps.ProgrammedMap`, axis z, ``phi_c = 2 alpha``) and the OD
    deflected by ``-alpha``, the heading in the region is ``-alpha + 2 alpha h``: straight
    at h = 0.5, the two opposite lateral fields at h = 0 and h = 1. For ``|alpha| < 90 deg``
    the radial component of the velocity stays negative, so the OD is globally
    asymptotically stable (``|x - x*|`` decreases).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ._arrays import as_points
from .locality import smoothstep
from .original import LinearDS

__all__ = ["DeflectedLinearDS", "OverObstacleMap", "PathLocality"]


def _horizontal_unit(v: np.ndarray) -> np.ndarray:
    v = np.array([v[0], v[1], 0.0], dtype=float)
    n = np.linalg.norm(v)
    if n < 1e-9:
        raise ValueError("start and target must differ horizontally (the path direction)")
    return v / n


class PathLocality:
    """l(x) in [0, 1]: 1 along the path from ``start`` towards ``target``, 0 near the target.

    With ``p`` the distance along the path from the start (m) and ``q`` the lateral
    distance from it (m)::

        l = smoothstep((p_end - p) / fade) * smoothstep((p - p_begin) / fade)
            * smoothstep((lateral - |q|) / fade)

    with ``p_end = |target - start| - target_clearance`` and ``p_begin = -behind``.
    l is C1 and exactly 0 within ``target_clearance`` of the target along the path.

    Parameters
    ----------
    start, target : array, shape (3,)
    target_clearance : float
        Distance before the target (along the path) where l reaches 0 (m).
    behind : float
        How far behind the start l stays active (m).
    lateral : float
        Half-width of the active band (m).
    fade : float
        Width of every smooth transition (m).
    """

    def __init__(self, start, target, target_clearance: float = 0.08, behind: float = 0.15,
                 lateral: float = 0.2, fade: float = 0.05) -> None:
        self.start = np.asarray(start, dtype=float).reshape(3)
        self.target = np.asarray(target, dtype=float).reshape(3)
        self.u = _horizontal_unit(self.target - self.start)
        self.w = np.cross(self.u, [0.0, 0.0, 1.0])
        length = float(np.dot(self.target - self.start, self.u))
        if not 0 < target_clearance + fade < length:
            raise ValueError(f"target_clearance + fade must be positive and < path length "
                             f"{length:.3f} m, got {target_clearance} + {fade}")
        if min(behind, lateral, fade) <= 0:
            raise ValueError(f"behind, lateral and fade must be > 0 m, got {behind}, {lateral}, "
                             f"{fade}")
        self.p_end = length - float(target_clearance)
        self.behind, self.lateral, self.fade = float(behind), float(lateral), float(fade)

    def progress(self, X: np.ndarray) -> np.ndarray:
        """Distance along the path from the start, shape (n,)."""
        return (np.asarray(X, dtype=float) - self.start) @ self.u

    def __call__(self, X: np.ndarray) -> np.ndarray:
        D = np.asarray(X, dtype=float) - self.start
        p, q = D @ self.u, D @ self.w
        f = self.fade
        return (smoothstep((self.p_end - p) / f) * smoothstep((p + self.behind) / f)
                * smoothstep((self.lateral - np.abs(q)) / f))


class OverObstacleMap:
    """Rotation that climbs to ``z_safe`` then flies level (module docstring).

    The desired heading in the vertical plane of the path, measured from ``u`` towards +z,
    is ``climb_angle`` below ``z_safe - band`` and blends (smoothstep) to 0 at ``z_safe``.
    The rotation angle is ``phi(x) = clip(theta_des - theta_f, -pi, pi)`` with ``theta_f``
    the heading of the original velocity f(x), about the axis ``w``, times the locality.

    Parameters
    ----------
    od : callable, (n, 3) -> (n, 3)
        The original dynamics the map reshapes (to read ``theta_f``).
    locality : PathLocality
    z_safe : float
        Altitude (world z, m) to fly at.
    climb_angle : float
        Heading while climbing (rad); above pi/2 also moves back.
    band : float
        Altitude range (m) of the blend to level flight.
    """

    dim = 3

    def __init__(self, od: Callable[[np.ndarray], np.ndarray], locality: PathLocality,
                 z_safe: float, climb_angle: float = np.deg2rad(110.0), band: float = 0.05
                 ) -> None:
        if not 0.0 < climb_angle < np.pi:
            raise ValueError(f"climb_angle must lie in (0, pi) rad, got {climb_angle}")
        if band <= 0:
            raise ValueError(f"band must be > 0 m, got {band}")
        self.od, self.locality = od, locality
        self.z_safe, self.climb_angle, self.band = float(z_safe), float(climb_angle), float(band)

    def evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rotation vectors (n, 3) and speed (n,) (zero)."""
        X, _ = as_points(X, 3)
        F = self.od(X)
        theta_f = np.arctan2(F[:, 2], F @ self.locality.u)
        level = smoothstep((X[:, 2] - (self.z_safe - self.band)) / self.band)
        theta_des = self.climb_angle * (1.0 - level)
        phi = np.clip(theta_des - theta_f, -np.pi, np.pi) * self.locality(X)
        return phi[:, None] * self.locality.w, np.zeros(X.shape[0])

    def rotation(self, X: np.ndarray) -> np.ndarray:
        return self.evaluate(X)[0]

    def speed(self, X: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(X)[0])


class DeflectedLinearDS:
    """``f(x) = R_z(angle * l(x)) cap(-A (x - x*))`` (module docstring).

    Parameters
    ----------
    A : array, shape (3, 3)
    attractor : array, shape (3,)
    angle : float
        Deflection in the region (rad), ``|angle| < pi / 2``; positive turns
        counter-clockwise seen from above.
    locality : callable, (n, 3) -> (n,)
    max_speed : float, optional
    """

    def __init__(self, A: np.ndarray, attractor: np.ndarray, angle: float,
                 locality: Callable[[np.ndarray], np.ndarray], max_speed: float | None = None
                 ) -> None:
        if not abs(angle) < np.pi / 2:
            raise ValueError(f"od.angle must satisfy |angle| < pi/2 rad for stability, got "
                             f"{angle}")
        self.base = LinearDS(A, attractor, max_speed=max_speed)
        if self.base.dim != 3:
            raise ValueError(f"DeflectedLinearDS is 3-D, got A of shape {self.base.A.shape}")
        self.dim = 3
        self.angle = float(angle)
        self.locality = locality

    @property
    def attractor(self) -> np.ndarray:
        return self.base.attractor

    @attractor.setter
    def attractor(self, value: np.ndarray) -> None:
        self.base.attractor = value

    def __call__(self, x: np.ndarray) -> np.ndarray:
        X, single = as_points(x, 3)
        V = self.base(X)
        a = self.angle * self.locality(X)
        c, s = np.cos(a), np.sin(a)
        out = np.stack([c * V[:, 0] - s * V[:, 1], s * V[:, 0] + c * V[:, 1], V[:, 2]], axis=1)
        return out[0] if single else out
