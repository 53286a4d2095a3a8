"""Rotation matrices from angles (2-D) and rotation vectors (3-D)."""

from __future__ import annotations

import numpy as np


def rotation_matrix_2d(angle: np.ndarray) -> np.ndarray:
    """Planar rotations.

    Parameters
    ----------
    angle : array, shape (n,)
        Signed angles in radians (counter-clockwise positive).

    Returns
    -------
    R : array, shape (n, 2, 2)
    """
    a = np.asarray(angle, dtype=float).reshape(-1)
    c, s = np.cos(a), np.sin(a)
    R = np.empty((a.size, 2, 2))
    R[:, 0, 0], R[:, 0, 1] = c, -s
    R[:, 1, 0], R[:, 1, 1] = s, c
    return R


def rodrigues(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrices from rotation vectors (axis times angle), Rodrigues' formula.

    ``R = I + a(theta) K + b(theta) K^2`` with ``K = [v]_x``, ``a = sin(theta)/theta`` and
    ``b = (1 - cos(theta))/theta^2``; both coefficients switch to their Taylor series below
    1e-4 rad so R is smooth (no jump to I) through ``theta = 0``.

    Parameters
    ----------
    rotvec : array, shape (n, 3)

    Returns
    -------
    R : array, shape (n, 3, 3)
    """
    v = np.asarray(rotvec, dtype=float).reshape(-1, 3)
    theta2 = np.einsum("ij,ij->i", v, v)
    theta = np.sqrt(theta2)
    small = theta < 1e-4
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    K = np.zeros((v.shape[0], 3, 3))
    K[:, 0, 1], K[:, 0, 2] = -v[:, 2], v[:, 1]
    K[:, 1, 0], K[:, 1, 2] = v[:, 2], -v[:, 0]
    K[:, 2, 0], K[:, 2, 1] = -v[:, 1], v[:, 0]
    return np.eye(3) + a[:, None, None] * K + b[:, None, None] * (K @ K)
