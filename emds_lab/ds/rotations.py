"""Rotations from angles (2-D) and rotation vectors (3-D): as matrices, or applied to vectors.

The ``rotate_*`` functions apply the same rotation as the matrix functions without
building the (n, d, d) matrices: the EMDS velocity uses them (about twice as fast for one
point, and less memory for a batch); the matrices remain for ``EMDS.matrix``.
"""

from __future__ import annotations

import math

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
    a, b = _rodrigues_coefficients(np.einsum("ij,ij->i", v, v))
    K = np.zeros((v.shape[0], 3, 3))
    K[:, 0, 1], K[:, 0, 2] = -v[:, 2], v[:, 1]
    K[:, 1, 0], K[:, 1, 2] = v[:, 2], -v[:, 0]
    K[:, 2, 0], K[:, 2, 1] = -v[:, 1], v[:, 0]
    return np.eye(3) + a[:, None, None] * K + b[:, None, None] * (K @ K)


def _rodrigues_coefficients(theta2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``a = sin(theta)/theta`` and ``b = (1 - cos(theta))/theta^2`` with the Taylor series
    below 1e-4 rad, exactly as in :func:`rodrigues`."""
    theta = np.sqrt(theta2)
    small = theta < 1e-4
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    return a, b


def rotate_2d(angle: np.ndarray, V: np.ndarray) -> np.ndarray:
    """``rotation_matrix_2d(angle) @ v`` for each row, without the matrices.

    Parameters
    ----------
    angle : array, shape (n,)
    V : array, shape (n, 2)

    Returns
    -------
    array, shape (n, 2)
    """
    if V.shape[0] == 1:  # one point: floats (numpy costs ~0.4 us an op)
        a, (v0, v1) = float(angle[0]), V[0].tolist()
        c, s = math.cos(a), math.sin(a)
        return np.array([[c * v0 - s * v1, s * v0 + c * v1]])
    c, s = np.cos(angle), np.sin(angle)
    v0, v1 = V[:, 0], V[:, 1]
    out = np.empty(V.shape)
    out[:, 0] = c * v0 - s * v1
    out[:, 1] = s * v0 + c * v1
    return out


def rotate_rodrigues(rotvec: np.ndarray, V: np.ndarray) -> np.ndarray:
    """``rodrigues(rotvec) @ v`` for each row: ``v + a (k x v) + b k x (k x v)``.

    ``K v = k x v`` for ``K = [k]_x``, so this is the matrix form of :func:`rodrigues`
    applied to v, term by term.

    Parameters
    ----------
    rotvec : array, shape (n, 3)
    V : array, shape (n, 3)

    Returns
    -------
    array, shape (n, 3)
    """
    k = np.asarray(rotvec, dtype=float).reshape(-1, 3)
    if V.shape[0] == 1:
        return np.array([_rotate_one(k[0].tolist(), V[0].tolist())])
    a, b = _rodrigues_coefficients(np.einsum("ij,ij->i", k, k))
    kv = _cross(k, V)
    return V + a[:, None] * kv + b[:, None] * _cross(k, kv)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (np.cross costs ~10 us a call)."""
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    out = np.empty(b.shape)
    out[:, 0] = a1 * b2 - a2 * b1
    out[:, 1] = a2 * b0 - a0 * b2
    out[:, 2] = a0 * b1 - a1 * b0
    return out


def _cross3(a: list[float], b: list[float]) -> list[float]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _rotate_one(k: list[float], v: list[float]) -> list[float]:
    """:func:`rotate_rodrigues` of one vector, in floats (same coefficients and terms)."""
    theta2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2]
    theta = math.sqrt(theta2)
    if theta < 1e-4:
        a, b = 1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0
    else:
        a, b = math.sin(theta) / theta, (1.0 - math.cos(theta)) / theta**2
    kv = _cross3(k, v)
    kkv = _cross3(k, kv)
    return [v[i] + a * kv[i] + b * kkv[i] for i in range(3)]
