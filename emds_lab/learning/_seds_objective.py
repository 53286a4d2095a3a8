"""SEDS's parameterisation, bounds and loss (the estimator is :mod:`.seds`).

``theta`` packs, per component k, the prior logit, the mean, the log-diagonal Cholesky
factor of Sigma_k and the factors ``L_k``, ``S_k`` of ``A_k = -(L_k L_k^T + margin I) +
(S_k - S_k^T)`` (:class:`Layout`). The loss is the normalised mean squared velocity error
plus a penalty on ``|A_k|_F`` above the rate cap, with its analytic gradient (2-D:
compiled, :func:`._seds_kernel.objective_2d`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._seds_kernel import objective_2d

__all__ = ["Layout", "box_bounds", "log_resp", "lse", "objective", "unpack"]


@dataclass
class Layout:
    """Index layout of the flat parameter vector of K components in d dimensions."""

    K: int
    d: int

    def __post_init__(self) -> None:
        d = self.d
        self.tril = np.tril_indices(d)
        self.stril = np.tril_indices(d, -1)
        sizes = [("w", 1), ("mu", d), ("C", len(self.tril[0])), ("L", d * d),
                 ("S", len(self.stril[0]))]
        self.slices, start = {}, 0
        for name, size in sizes:
            self.slices[name] = slice(start * self.K, (start + size) * self.K)
            self.slices[name + "_size"] = size
            start += size
        self.size = start * self.K

    def get(self, theta: np.ndarray, name: str) -> np.ndarray:
        return theta[self.slices[name]].reshape(self.K, self.slices[name + "_size"])


def unpack(theta: np.ndarray, lay: Layout, margin: float):
    K, d = lay.K, lay.d
    w = lay.get(theta, "w")[:, 0]
    mu = lay.get(theta, "mu")
    C = np.zeros((K, d, d))
    C[:, lay.tril[0], lay.tril[1]] = lay.get(theta, "C")
    diag = np.arange(d)
    C[:, diag, diag] = np.exp(C[:, diag, diag])
    L = lay.get(theta, "L").reshape(K, d, d)
    S = np.zeros((K, d, d))
    S[:, lay.stril[0], lay.stril[1]] = lay.get(theta, "S")
    A = -(L @ L.transpose(0, 2, 1) + margin * np.eye(d)) + (S - S.transpose(0, 2, 1))
    return w, mu, C, L, A


def lse(a: np.ndarray, axis=None, keepdims: bool = False) -> np.ndarray:
    """log-sum-exp (numpy only: scipy's is several times slower on these small arrays)."""
    if axis is None and not keepdims:  # of all entries (the prior logits): a scalar, the
        m = a.max()                    # same bits without np.max's and np.squeeze's wrappers
        return m + np.log(np.exp(a - m).sum())
    m = np.max(a, axis=axis, keepdims=True)
    out = m + np.log(np.sum(np.exp(a - m), axis=axis, keepdims=True))
    return out if keepdims else np.squeeze(out, axis=axis)


def log_resp(Z: np.ndarray, w: np.ndarray, mu: np.ndarray, C: np.ndarray):
    """Log joint l (n, K), whitened residuals U (K, n, d), inverse factors (K, d, d).

    The Cholesky diagonals are bounded away from 0 (see :func:`box_bounds`), so the batched
    inverse of the small triangular factors is well conditioned."""
    K, d = mu.shape
    logpi = w - lse(w)
    Cinv = np.linalg.inv(C)
    U = (Z[None, :, :] - mu[:, None, :]) @ Cinv.transpose(0, 2, 1)  # (K, n, d)
    logdet = np.sum(np.log(np.diagonal(C, axis1=1, axis2=2)), axis=1)
    l = (logpi - logdet - 0.5 * d * np.log(2 * np.pi))[None, :] - 0.5 * np.sum(U * U, axis=2).T
    return l, U, Cinv


def objective(theta, Z, Y, lay: Layout, margin: float, scale: float, rate_cap: float):
    """Normalised MSE plus the rate-cap penalty, and its gradient with respect to theta:
    the compiled :func:`._seds_kernel.objective_2d` in 2-D (faster than numpy at these
    sizes), :func:`objective_batched` otherwise."""
    if lay.d == 2:
        return objective_2d(theta, Z, Y, lay.K, margin, scale, rate_cap)
    return objective_batched(theta, Z, Y, lay, margin, scale, rate_cap)


def objective_batched(theta, Z, Y, lay: Layout, margin: float, scale: float,
                       rate_cap: float):
    """:func:`objective` for any d, by batched matrix products over the K components
    (``(K, n, d)`` arrays): with d <= 3 these are faster than the equivalent ``einsum``
    calls."""
    d = lay.d
    w, mu, C, L, A = unpack(theta, lay, margin)
    l, U, Cinv = log_resp(Z, w, mu, C)
    g = np.exp(l - lse(l, axis=1, keepdims=True)).T  # (K, n)
    AZ = Z @ A.transpose(0, 2, 1)  # (K, n, d): A_k z_n
    gk = g[:, :, None]
    F = np.sum(gk * AZ, axis=0)
    R = F - Y
    J = scale * np.sum(R * R)
    norms = np.sqrt(np.sum(A * A, axis=(1, 2)))
    excess = np.maximum(norms - rate_cap, 0.0) / rate_cap
    J += float(np.sum(excess**2))
    dg = 2.0 * scale * np.sum(AZ * R[None, :, :], axis=2)  # (K, n)
    dl = g * (dg - np.sum(g * dg, axis=0, keepdims=True))  # (K, n)
    grad = np.empty_like(theta)
    gw = dl.sum(axis=1)
    dlU = dl[:, :, None] * U  # (K, n, d)
    gmu = np.sum((Cinv.transpose(0, 2, 1) @ dlU.sum(axis=1)[:, :, None]), axis=2)
    M = dlU.transpose(0, 2, 1) @ U - gw[:, None, None] * np.eye(d)
    GC = Cinv.transpose(0, 2, 1) @ M
    diag = np.arange(d)
    GC[:, diag, diag] *= C[:, diag, diag]  # log-diagonal chain rule
    GA = (2.0 * scale) * ((gk * R[None, :, :]).transpose(0, 2, 1) @ Z)
    GA += (2.0 * excess / (rate_cap * np.maximum(norms, 1e-300)))[:, None, None] * A
    GAs = GA + GA.transpose(0, 2, 1)
    gL = -GAs @ L
    gS = (GA - GA.transpose(0, 2, 1))[:, lay.stril[0], lay.stril[1]]
    grad[lay.slices["w"]] = gw
    grad[lay.slices["mu"]] = gmu.ravel()
    grad[lay.slices["C"]] = GC[:, lay.tril[0], lay.tril[1]].ravel()
    grad[lay.slices["L"]] = gL.ravel()
    grad[lay.slices["S"]] = gS.ravel()
    return J, grad


def box_bounds(lay: Layout, Z: np.ndarray, reg_covar: float) -> list[tuple]:
    """L-BFGS-B bounds per entry of theta (standardised units, see the module docstring)."""
    K, d = lay.K, lay.d
    bounds: list[tuple] = [(None, None)] * lay.size
    lo, hi = Z.min(axis=0) - 1.0, Z.max(axis=0) + 1.0
    mu = lay.slices["mu"]
    for i in range(K * d):
        bounds[mu.start + i] = (float(lo[i % d]), float(hi[i % d]))
    c0 = lay.slices["C"].start
    diag = [j for j, (r, c) in enumerate(zip(*lay.tril)) if r == c]
    size = lay.slices["C_size"]
    for k in range(K):
        for j in range(size):
            bounds[c0 + k * size + j] = ((0.5 * np.log(reg_covar), np.log(10.0)) if j in diag
                                         else (-10.0, 10.0))
    w = lay.slices["w"]
    for i in range(K):
        bounds[w.start + i] = (-30.0, 30.0)
    return bounds
