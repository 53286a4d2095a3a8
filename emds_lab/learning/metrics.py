"""Accuracy measures for learned dynamics: velocity error and trajectory distance."""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

__all__ = ["dtw_distance", "dtw_sum", "relative_velocity_error", "reproduce", "speed_dispersion"]


def dtw_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Dynamic-time-warping distance between two trajectories, per matched step.

    Classic DTW with Euclidean point cost and steps (1,0), (0,1), (1,1); the
    accumulated cost is divided by the length of the optimal warping path, so
    the result is a mean point-to-point distance in the units of ``a``.

    Parameters
    ----------
    a : array, shape (n, d)
    b : array, shape (m, d)

    Returns
    -------
    float
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    cost = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1).tolist()
    n, m = len(cost), len(cost[0])
    inf = float("inf")
    # acc[j], steps[j] hold the previous row; row i is built left to right.
    acc = [0.0] + [inf] * m
    steps = [0] * (m + 1)
    for i in range(n):
        row_c = cost[i]
        new_acc = [inf] * (m + 1)
        new_steps = [0] * (m + 1)
        for j in range(1, m + 1):
            diag, up, left = acc[j - 1], acc[j], new_acc[j - 1]
            if diag <= up and diag <= left:
                best, st = diag, steps[j - 1]
            elif up <= left:
                best, st = up, steps[j]
            else:
                best, st = left, new_steps[j - 1]
            new_acc[j] = row_c[j - 1] + best
            new_steps[j] = st + 1
        acc, steps = new_acc, new_steps
        acc[0] = inf
    return float(acc[m] / steps[m])


def dtw_sum(a: np.ndarray, b: np.ndarray) -> float:
    """Unnormalised DTW distance: the least sum of Euclidean point costs along a warping
    path (steps (1,0), (0,1), (1,1)) between ``a`` (n, d) and ``b`` (m, d).

    Row by row: with ``S`` the running sum of a row's costs, ``D[i, j] - S[j]`` is the
    running minimum of ``min(D[i-1, j], D[i-1, j-1]) - S[j-1]``, one vectorised pass."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) > len(b):
        a, b = b, a
    cost = np.linalg.norm(b[:, None, :] - a[None, :, :], axis=-1)  # rows: the longer one
    prev = np.cumsum(cost[0])
    for c in cost[1:]:
        m = np.minimum(prev, np.concatenate(([np.inf], prev[:-1])))
        s = np.cumsum(c)
        prev = np.minimum.accumulate(m - (s - c)) + s
    return float(prev[-1])


def relative_velocity_error(
    field: Callable[[np.ndarray], np.ndarray], X: np.ndarray, Xdot: np.ndarray
) -> float:
    """Mean velocity error relative to the mean demonstrated speed.

    ``mean_i |field(X_i) - Xdot_i| / mean_i |Xdot_i|``.

    Parameters
    ----------
    field : callable
        (n, d) -> (n, d) velocities (a learned model's ``predict``).
    X, Xdot : array, shape (n, d)
    """
    err = np.linalg.norm(field(np.asarray(X, float)) - Xdot, axis=1)
    return float(err.mean() / np.linalg.norm(Xdot, axis=1).mean())


def reproduce(
    field: Callable[[np.ndarray], np.ndarray], demos: Sequence, dt: float | None = None
) -> list[np.ndarray]:
    """Roll a learned field out from each demonstration's start (RK4, all starts at once).

    Parameters
    ----------
    field : callable
        (n, d) -> (n, d) velocities (a model's ``predict``).
    demos : sequence of Demonstration
    dt : float, optional
        Step; default: each demonstration's mean time step. Demonstrations sharing a step
        are integrated together as one batch.

    Returns
    -------
    list of array, shape (T_i, d)
        One trajectory per demonstration, as many points as the demonstration.
    """
    steps = [float(dt) if dt is not None else float(np.mean(np.diff(d.t))) for d in demos]
    out: list[np.ndarray | None] = [None] * len(demos)
    for step in dict.fromkeys(steps):
        idx = [i for i, s in enumerate(steps) if s == step]
        n = max(len(demos[i]) for i in idx)
        X = np.array([demos[i].pos[0] for i in idx], dtype=float)
        traj = np.empty((n, len(idx), X.shape[1]))
        traj[0] = X
        for k in range(1, n):
            k1 = field(X)
            k2 = field(X + 0.5 * step * k1)
            k3 = field(X + 0.5 * step * k2)
            k4 = field(X + step * k3)
            X = X + (step / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            traj[k] = X
        for j, i in enumerate(idx):
            out[i] = traj[: len(demos[i]), j]
    return out


def speed_dispersion(demos: Sequence, min_speed_fraction: float = 0.2) -> dict[str, float]:
    """How differently demonstrations move through the same place.

    For every ordered pair of demonstrations (a, b) and every point of a, the nearest
    point of b (in position) is its match; points slower than ``min_speed_fraction`` of
    their demonstration's top speed (the ends, at rest) are left out. Returned, over all
    matches: ``log_speed_ratio_median`` and ``_mean`` of ``|log(|v_a| / |v_b|)|``, and
    ``angle_deg_median``, the median angle between the two velocities. A first-order
    autonomous field has one velocity per place, so this spread is error that no such
    field can remove; it says whether a synthetic benchmark is as hard as real data.

    Parameters
    ----------
    demos : sequence of Demonstration, at least 2 (velocities estimated with
        :func:`~emds_lab.learning.demonstrations.estimate_velocities` where absent)
    """
    from scipy.spatial import cKDTree

    from .demonstrations import estimate_velocities

    if not 0.0 < min_speed_fraction < 1.0:
        raise ValueError(f"min_speed_fraction must be in (0, 1), got {min_speed_fraction!r}")
    demos = [d if d.vel is not None else estimate_velocities(d) for d in demos]
    if len(demos) < 2:
        raise ValueError(f"speed_dispersion needs at least 2 demonstrations, got {len(demos)}")
    dims = sorted({d.pos.shape[1] for d in demos})
    if len(dims) > 1:
        raise ValueError(f"speed_dispersion: the demonstrations have dimensions {dims}; "
                         "expected one")
    speeds = [np.linalg.norm(d.vel, axis=1) for d in demos]
    trees = [cKDTree(d.pos) for d in demos]
    ratios, angles = [], []
    for i, a in enumerate(demos):
        keep = speeds[i] > min_speed_fraction * speeds[i].max()
        for j, b in enumerate(demos):
            if i == j:
                continue
            _, k = trees[j].query(a.pos[keep])
            ok = speeds[j][k] > min_speed_fraction * speeds[j].max()
            sa, sb = speeds[i][keep][ok], speeds[j][k][ok]
            ratios.append(np.abs(np.log(sa / sb)))
            cos = np.sum(a.vel[keep][ok] * b.vel[k][ok], axis=1) / (sa * sb)
            angles.append(np.arccos(np.clip(cos, -1.0, 1.0)))
    r, ang = np.concatenate(ratios), np.concatenate(angles)
    if not r.size:
        raise ValueError("speed_dispersion: no two demonstrations move faster than "
                         f"{min_speed_fraction} of their top speed at a shared place "
                         "(demonstrations at rest?)")
    return {"log_speed_ratio_median": float(np.median(r)),
            "log_speed_ratio_mean": float(np.mean(r)),
            "angle_deg_median": float(np.degrees(np.median(ang)))}
