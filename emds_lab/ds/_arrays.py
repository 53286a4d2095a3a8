"""Input checking shared by the model classes: one point ``(d,)`` or a batch ``(n, d)``."""

from __future__ import annotations

import numpy as np


def as_points(x: np.ndarray, dim: int | None = None, name: str = "x") -> tuple[np.ndarray, bool]:
    """Return ``x`` as a float batch of shape (n, d) and whether it was a single point.

    Parameters
    ----------
    x : array, shape (d,) or (n, d)
    dim : int, optional
        Expected dimension d; a mismatch raises ``ValueError``.
    name : str
        Name used in error messages.

    Returns
    -------
    X : array, shape (n, d)
    single : bool
        True when ``x`` was one point of shape (d,).
    """
    X = np.asarray(x, dtype=float)
    single = X.ndim == 1
    if single:
        X = X[None, :]
    if X.ndim != 2:
        raise ValueError(f"{name} must have shape (d,) or (n, d), got shape {np.shape(x)}")
    if dim is not None and X.shape[1] != dim:
        raise ValueError(f"{name} must have dimension {dim}, got shape {np.shape(x)}")
    return X, single


def as_signal(s: np.ndarray | float, n: int, name: str = "s") -> np.ndarray:
    """Return the external signal as a batch of shape (n, m).

    A scalar is a 1-D signal; a vector (m,) is shared by all n points; (n, m) is used as is.
    """
    S = np.asarray(s, dtype=float)
    if S.ndim == 0:
        S = S.reshape(1, 1)
    elif S.ndim == 1:
        S = S[None, :]
    if S.ndim != 2:
        raise ValueError(f"{name} must be a scalar, shape (m,) or (n, m), got shape {np.shape(s)}")
    if S.shape[0] == 1 and n != 1:
        S = np.broadcast_to(S, (n, S.shape[1]))
    elif S.shape[0] != n:
        raise ValueError(f"{name} has {S.shape[0]} rows but there are {n} points")
    return S


def as_activation(h: np.ndarray | float, n: int, name: str = "h") -> np.ndarray:
    """Return the activation as shape (n,), checked to lie in [0, 1]."""
    if isinstance(h, float):  # the common single value: no array reductions
        if not 0.0 <= h <= 1.0:  # also rejects NaN
            raise ValueError(f"{name} must lie in [0, 1], got min {h}, max {h}")
        return np.array([h]) if n == 1 else np.full(n, h)
    H = np.asarray(h, dtype=float).reshape(-1)
    if H.size == 1:
        H = np.full(n, float(H[0]))
    elif H.size != n:
        raise ValueError(f"{name} must be a scalar or have {n} values, got shape {np.shape(h)}")
    lo, hi = H.min(), H.max()
    if not (lo >= 0.0 and hi <= 1.0):  # also rejects NaN
        raise ValueError(f"{name} must lie in [0, 1], got min {lo}, max {hi}")
    return H
