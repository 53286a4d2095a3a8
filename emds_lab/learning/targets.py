"""Reshaping targets: the rotation and speed scaling that turn f(x) into a demonstrated v.

For each demonstration point with original velocity ``f = f(x)`` and demonstrated
velocity ``v``:

- speed: ``kappa = |v| / |f| - 1`` (so ``(1 + kappa) |f| = |v|``);
- 2-D rotation: the signed angle ``phi = atan2(f x v, f . v)``, unwrapped along each
  demonstration (a jump of more than pi between consecutive points gets 2 pi added or
  subtracted), so the GP sees a continuous target; then each demonstration is shifted by
  a multiple of 2 pi so that its median target lies within pi of a common reference, the
  circular mean of all demonstrations' medians: the demonstrations agree on the branch
  instead of sitting a full turn apart (the median, not the first point: at the start of
  a demonstration the speed is small and the angle noisy, and one bad first point would
  put the whole demonstration on another branch);
- 3-D rotation: the rotation vector ``u = phi w / |w|`` with ``w = f_hat x v_hat`` and
  ``phi = atan2(|w|, f_hat . v_hat)``; parallel vectors give ``u = 0``; antiparallel
  ones (``|w|`` tiny and ``f . v < 0``) take the axis of the previous point of the same
  demonstration if it is orthogonal enough to f, else an axis orthogonal to f built from
  the coordinate axis least aligned with it.

Points where ``|f|`` or ``|v|`` is below ``min_speed`` carry no direction: they are
marked invalid and skipped by the learners.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ReshapingTargets", "reshaping_targets", "unwrap_by_group"]

_PARALLEL_TOL = 1e-9


@dataclass
class ReshapingTargets:
    """Targets per point.

    Attributes
    ----------
    rotation : array, shape (n,) for d = 2, (n, 3) for d = 3
    kappa : array, shape (n,)
    valid : array of bool, shape (n,)
        False where ``|f|`` or ``|v|`` is below ``min_speed`` (targets there are 0).
    """

    rotation: np.ndarray
    kappa: np.ndarray
    valid: np.ndarray


def unwrap_by_group(angle: np.ndarray, groups: np.ndarray | None, valid: np.ndarray) -> np.ndarray:
    """Unwrap angles (n,) along each group, over the valid points only, in row order, on a
    common branch (see the module docstring)."""
    out = np.array(angle, dtype=float)
    keys = [None] if groups is None else list(dict.fromkeys(np.asarray(groups).tolist()))
    parts = []
    for g in keys:
        idx = np.flatnonzero(valid if groups is None else (valid & (groups == g)))
        if idx.size:
            out[idx] = np.unwrap(out[idx])
            parts.append(idx)
    if parts:
        med = np.array([np.median(out[idx]) for idx in parts])
        ref = float(np.arctan2(np.mean(np.sin(med)), np.mean(np.cos(med))))
        for idx, m in zip(parts, med):
            out[idx] += 2.0 * np.pi * np.round((ref - m) / (2.0 * np.pi))
    return out


def _orthogonal_axis(f_hat: np.ndarray) -> np.ndarray:
    e = np.zeros(3)
    e[int(np.argmin(np.abs(f_hat)))] = 1.0
    w = np.cross(f_hat, e)
    return w / np.linalg.norm(w)


def reshaping_targets(
    F: np.ndarray, V: np.ndarray, groups: np.ndarray | None = None, min_speed: float = 1e-6
) -> ReshapingTargets:
    """Rotation and speed targets that map each ``F[i]`` onto ``V[i]``.

    Parameters
    ----------
    F : array, shape (n, d)
        Original dynamics at the demonstration points, d = 2 or 3.
    V : array, shape (n, d)
        Demonstrated velocities.
    groups : array, shape (n,), optional
        Demonstration ids; 2-D angles are unwrapped per demonstration (whole set if None).
    min_speed : float
        Points with ``|f|`` or ``|v|`` below this are invalid.
    """
    F = np.asarray(F, dtype=float)
    V = np.asarray(V, dtype=float)
    n, d = F.shape
    if d not in (2, 3):
        raise ValueError(f"reshaping targets need d = 2 or 3, got d = {d}")
    nf = np.linalg.norm(F, axis=1)
    nv = np.linalg.norm(V, axis=1)
    valid = (nf > min_speed) & (nv > min_speed)
    kappa = np.where(valid, nv / np.where(valid, nf, 1.0) - 1.0, 0.0)
    Fh = F / np.where(valid, nf, 1.0)[:, None]
    Vh = V / np.where(valid, nv, 1.0)[:, None]
    dot = np.sum(Fh * Vh, axis=1)
    if d == 2:
        cross = Fh[:, 0] * Vh[:, 1] - Fh[:, 1] * Vh[:, 0]
        phi = np.where(valid, np.arctan2(cross, dot), 0.0)
        return ReshapingTargets(unwrap_by_group(phi, groups, valid), kappa, valid)
    W = np.cross(Fh, Vh)
    nw = np.linalg.norm(W, axis=1)
    phi = np.arctan2(nw, dot)
    rot = np.zeros((n, 3))
    regular = valid & (nw > _PARALLEL_TOL)
    rot[regular] = (phi[regular] / nw[regular])[:, None] * W[regular]
    anti = np.flatnonzero(valid & (nw <= _PARALLEL_TOL) & (dot < 0))
    for i in anti:
        axis = None
        if i > 0 and valid[i - 1] and (groups is None or groups[i - 1] == groups[i]):
            prev = rot[i - 1]
            prev = prev - (prev @ Fh[i]) * Fh[i]
            if np.linalg.norm(prev) > 1e-3:
                axis = prev / np.linalg.norm(prev)
        if axis is None:
            axis = _orthogonal_axis(Fh[i])
        rot[i] = np.pi * axis
    return ReshapingTargets(rot, kappa, valid)
