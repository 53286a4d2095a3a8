"""Learning h_s(s): from a teacher's slider samples, or from demonstrated velocities (eq. 6).

Teacher samples
    Pairs (s, h) recorded while a teacher moves a slider (paper, section IV-A), fitted by
    the GP activation model :class:`emds_lab.ds.GPActivation` (squared-exponential kernel,
    hyper-parameters given or optimised). Sample files: ``.npz`` with arrays ``s`` (n,) or
    (n, m) and ``h`` (n,); or ``.csv`` with columns ``s0, ..., s{m-1}, h`` (a single ``s``
    column is accepted for m = 1). h must lie in [0, 1].

Demonstrated velocities (paper, section V-A.2, eq. 6)
    At each demonstration point x with velocity xdot, the EMDS for fixed x is a curve
    ``G_x(h) = M(x, h) f(x)``; :func:`estimate_activation` line-searches h on a grid
    (default 0, 0.1, ..., 1), takes the grid value whose ``G_x`` is closest to xdot and
    refines between it and its better neighbour by projecting xdot on the segment
    ``[G_x(h_a), G_x(h_b)]`` (the "interpolate between the two closest values" of the
    paper). Points where h cannot be read off are skipped, with a reason:

    ``"small_f"``
        ``|f(x)|`` below ``min_speed``: G_x is (nearly) 0 for every h;
    ``"insensitive"``
        G_x moves by less than ``min_sensitivity * |f(x)|`` over the whole grid (e.g.
        outside the modulated region): not injective;
    ``"ambiguous"``
        another grid value, not adjacent to the best one, is a local minimum of the
        distance within ``ambiguity_tol * |f(x)|`` of the best (two different h explain
        xdot equally well);
    ``"unexplained"``
        the best distance exceeds ``max_residual * |xdot|``: no h reproduces the
        demonstrated velocity.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from emds_lab.ds import EMDS, GPActivation

from .demonstrations import read_csv_rows
from .errors import DataError, check_finite_array, read_npz

__all__ = [
    "ActivationEstimate",
    "estimate_activation",
    "fit_activation_from_samples",
    "fit_activation_from_velocities",
    "load_activation_samples",
    "save_activation_samples",
]

REASONS = ("ok", "small_f", "insensitive", "ambiguous", "unexplained")


class ActivationEstimate(NamedTuple):
    """Result of :func:`estimate_activation`; unpacks as ``h, valid, reasons``.

    Attributes
    ----------
    h : array, shape (n,)
        Estimated activation (NaN where not valid).
    valid : array of bool, shape (n,)
    reasons : array of str, shape (n,)
        ``"ok"`` or why the point was skipped (see the module docstring).
    """

    h: np.ndarray
    valid: np.ndarray
    reasons: np.ndarray

    def counts(self) -> dict[str, int]:
        """Number of points per reason."""
        return {r: int(np.sum(self.reasons == r)) for r in REASONS}


def estimate_activation(
    emds: EMDS,
    X: np.ndarray,
    Xdot: np.ndarray,
    grid: np.ndarray | None = None,
    min_speed: float = 1e-3,
    min_sensitivity: float = 0.1,
    ambiguity_tol: float = 0.05,
    max_residual: float = 0.5,
) -> ActivationEstimate:
    """Estimate h at each demonstration point by line search over h (paper, eq. 6).

    Parameters
    ----------
    emds : EMDS
        Provides ``velocity_at_h(X, h)`` and ``od``.
    X, Xdot : array, shape (n, d)
        Demonstration points and velocities.
    grid : array, shape (g,), optional
        Increasing h values in [0, 1]; default ``linspace(0, 1, 11)``.
    min_speed, min_sensitivity, ambiguity_tol, max_residual : float
        Skip thresholds (see the module docstring).
    """
    grid = np.linspace(0.0, 1.0, 11) if grid is None else np.asarray(grid, dtype=float)
    if grid.ndim != 1 or grid.size < 2 or np.any(np.diff(grid) <= 0) or grid[0] < 0 or grid[-1] > 1:
        raise ValueError(f"grid must be increasing values in [0, 1] (>= 2), got {grid}")
    X = np.asarray(X, dtype=float)
    Xdot = np.asarray(Xdot, dtype=float)
    if X.ndim != 2 or Xdot.shape != X.shape:
        raise ValueError(f"X and Xdot must both have shape (n, d), got {X.shape}, {Xdot.shape}")
    n, _ = X.shape
    G = np.stack([emds.velocity_at_h(X, float(h)) for h in grid], axis=1)  # (n, g, d)
    D = np.linalg.norm(G - Xdot[:, None, :], axis=2)  # (n, g)
    nf = np.linalg.norm(emds.od(X), axis=1)
    nv = np.linalg.norm(Xdot, axis=1)
    best = np.argmin(D, axis=1)
    rows = np.arange(n)
    # Better neighbour of the best grid value, then projection on the segment.
    left = np.maximum(best - 1, 0)
    right = np.minimum(best + 1, grid.size - 1)
    use_right = (best == 0) | ((best < grid.size - 1) & (D[rows, right] <= D[rows, left]))
    other = np.where(use_right, right, left)
    Ga, Gb = G[rows, best], G[rows, other]
    seg = Gb - Ga
    denom = np.sum(seg * seg, axis=1)
    t = np.clip(np.sum((Xdot - Ga) * seg, axis=1) / np.where(denom > 0, denom, 1.0), 0.0, 1.0)
    t = np.where(denom > 0, t, 0.0)
    h = grid[best] + t * (grid[other] - grid[best])
    residual = np.linalg.norm(Ga + t[:, None] * seg - Xdot, axis=1)

    spread = np.max(np.linalg.norm(G - G[:, :1, :], axis=2), axis=1)
    is_local_min = np.zeros_like(D, dtype=bool)
    is_local_min[:, 1:-1] = (D[:, 1:-1] <= D[:, :-2]) & (D[:, 1:-1] <= D[:, 2:])
    is_local_min[:, 0] = D[:, 0] <= D[:, 1]
    is_local_min[:, -1] = D[:, -1] <= D[:, -2]
    far_from_best = np.abs(np.arange(grid.size)[None, :] - best[:, None]) > 1
    near_best = D <= D[rows, best][:, None] + ambiguity_tol * nf[:, None]
    rival = is_local_min & far_from_best & near_best

    reasons = np.full(n, "ok", dtype=object)
    reasons[residual > max_residual * nv] = "unexplained"
    reasons[np.any(rival, axis=1)] = "ambiguous"
    reasons[spread < min_sensitivity * nf] = "insensitive"
    reasons[nf < min_speed] = "small_f"
    reasons = reasons.astype(str)
    valid = reasons == "ok"
    return ActivationEstimate(np.where(valid, h, np.nan), valid, reasons)


def fit_activation_from_samples(
    S: np.ndarray,
    H: np.ndarray,
    length_scale: float | list[float] | str = "auto",
    signal_std: float = 1.0,
    noise_std: float = 0.05,
    prior_mean: float = 0.0,
    optimize: bool = False,
) -> GPActivation:
    """GP activation model h_s(s) fitted on teacher samples (s (n,) or (n, m), h (n,)).

    ``length_scale="auto"``: all kernel hyper-parameters by marginal likelihood on the
    signal divided by its std per dimension (bounds in those units), then fixed: the fit
    does not depend on the signal's unit.
    """
    if isinstance(length_scale, str):
        if length_scale != "auto":
            raise ValueError(f"length_scale must be positive numbers or 'auto', got "
                             f"{length_scale!r}")
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

        S2 = np.asarray(S, dtype=float)
        S2 = S2[:, None] if S2.ndim == 1 else S2
        H2 = np.asarray(H, dtype=float).reshape(-1)
        if S2.ndim != 2 or S2.shape[0] != H2.shape[0] or S2.shape[0] < 2:
            raise ValueError(f"need S (n, m) and H (n,) with n >= 2, got {S2.shape}, {H2.shape}")
        std = np.std(S2, axis=0)
        std = np.where(std > 0, std, 1.0)
        kernel = (ConstantKernel(signal_std**2, (1e-4, 1e4))
                  * RBF(np.full(S2.shape[1], 0.3), (1e-3, 1e3))
                  + WhiteKernel(noise_std**2, (1e-10, 1e2)))
        k = GaussianProcessRegressor(kernel).fit(S2 / std, H2 - prior_mean).kernel_
        ls = np.atleast_1d(k.k1.k2.length_scale) * std
        length_scale = ls.tolist() if ls.size > 1 else float(ls[0])
        signal_std = float(np.sqrt(k.k1.k1.constant_value))
        noise_std = float(np.sqrt(k.k2.noise_level))
        optimize = False
    return GPActivation(length_scale=length_scale, signal_std=signal_std, noise_std=noise_std,
                        prior_mean=prior_mean, optimize=optimize).fit(S, H)


def fit_activation_from_velocities(
    emds: EMDS,
    X: np.ndarray,
    Xdot: np.ndarray,
    S: np.ndarray,
    grid: np.ndarray | None = None,
    estimate_kwargs: dict[str, Any] | None = None,
    **gp_kwargs: Any,
) -> tuple[GPActivation, ActivationEstimate]:
    """Eq. 6 then GP regression: h_s fitted on the (s, h) pairs that could be estimated.

    Parameters
    ----------
    emds : EMDS
    X, Xdot : array, shape (n, d)
    S : array, shape (n,) or (n, m)
        Signal recorded at each point.
    grid : array, optional
    estimate_kwargs : dict, optional
        Thresholds passed to :func:`estimate_activation`.
    **gp_kwargs
        Hyper-parameters of :func:`fit_activation_from_samples`.

    Returns
    -------
    model : GPActivation
    estimate : ActivationEstimate
    """
    S = np.asarray(S, dtype=float)
    S = S[:, None] if S.ndim == 1 else S
    if S.shape[0] != np.shape(X)[0]:
        raise ValueError(f"S must have one row per point ({np.shape(X)[0]}), got {S.shape}")
    est = estimate_activation(emds, X, Xdot, grid, **(estimate_kwargs or {}))
    if not np.any(est.valid):
        raise ValueError(f"no point gave an activation estimate: {est.counts()}")
    model = fit_activation_from_samples(S[est.valid], est.h[est.valid], **gp_kwargs)
    return model, est


def load_activation_samples(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read teacher samples (see the module docstring).

    Every failure (missing, empty, truncated or non-numeric file, wrong shapes, NaN,
    h outside [0, 1]) raises :class:`~emds_lab.learning.DataError` naming the file and field.

    Returns
    -------
    S : array, shape (n, m)
    H : array, shape (n,)
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"activation samples file {path} not found", path)
    if path.suffix.lower() == ".npz":
        data = read_npz(path, members=("s", "h"))
        missing = [k for k in ("s", "h") if k not in data]
        if missing:
            raise DataError(f"{path}: arrays {missing} missing (expected 's' and 'h'; found "
                            f"{sorted(data)})", path, missing[0])
        S = check_finite_array(data["s"], str(path), "s")
        H = check_finite_array(data["h"], str(path), "h")
    elif path.suffix.lower() == ".csv":
        rows = read_csv_rows(path)
        header = [h.strip() for h in rows[0]] if rows else []
        s_cols = (["s"] if "s" in header else
                  [f"s{j}" for j in range(len(header)) if f"s{j}" in header])
        if "h" not in header or not s_cols:
            raise DataError(f"{path}: header {header} needs columns 's0'[, 's1', ...] (or 's') "
                            "and 'h'", path, "header")
        if len(rows) < 2:
            raise DataError(f"{path}: header only, expected (s, h) data rows below it", path)
        cols = [header.index(c) for c in s_cols + ["h"]]
        vals = np.empty((len(rows) - 1, len(cols)))
        for r, row in enumerate(rows[1:]):
            if len(row) != len(header):
                raise DataError(f"{path}: data row {r + 1} has {len(row)} fields, header has "
                                f"{len(header)}", path, f"row {r + 1}")
            for j, c in enumerate(cols):
                try:
                    vals[r, j] = float(row[c])
                except ValueError:
                    raise DataError(f"{path}: data row {r + 1}, column {header[c]!r}: "
                                    f"{row[c]!r} is not a number", path, header[c]) from None
        S = check_finite_array(vals[:, :-1], str(path), "s")
        H = check_finite_array(vals[:, -1], str(path), "h")
    else:
        raise DataError(f"{path}: unknown samples format (expected .npz or .csv)", path)
    S = S[:, None] if S.ndim == 1 else S
    if S.ndim != 2 or H.ndim != 1 or S.shape[0] != H.shape[0] or H.size == 0:
        raise DataError(
            f"{path}: 's' has shape {S.shape} and 'h' {H.shape}; expected (n, m) and (n,) with "
            "n > 0", path, "s")
    if np.any(H < 0) or np.any(H > 1):
        raise DataError(f"{path}: 'h' must lie in [0, 1], got min {H.min()}, max {H.max()}",
                        path, "h")
    return S, H


def save_activation_samples(path: str | Path, S: np.ndarray, H: np.ndarray) -> Path:
    """Write teacher samples as ``.npz`` (arrays s, h) or ``.csv`` (columns s0.., h)."""
    path = Path(path)
    S = np.asarray(S, dtype=float)
    S = S[:, None] if S.ndim == 1 else S
    H = np.asarray(H, dtype=float).reshape(-1)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".npz":
        np.savez(path, s=S, h=H)
    elif path.suffix.lower() == ".csv":
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow([f"s{j}" for j in range(S.shape[1])] + ["h"])
            for srow, h in zip(S, H):
                w.writerow([repr(float(v)) for v in srow] + [repr(float(h))])
    else:
        raise ValueError(f"{path}: unknown samples format (expected .npz or .csv)")
    return path
