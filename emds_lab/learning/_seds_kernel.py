"""SEDS's 2-D loss and gradient as one compiled pass over the points (numba).

:func:`objective_2d` computes the formulas of
:func:`emds_lab.learning._seds_objective.objective_batched`, but in a single loop over the n points
with K-vectors of scratch, instead of some hundred numpy calls on (K, n) arrays: every
gradient term is a sum over the points, so nothing of size n is kept. It agrees with the
batched formulas to within 1e-12 relative (they add in different orders, and numba's
``exp`` is the C library's, not numpy's); ``tests/learning/test_seds.py`` holds it to
that. Compiled on first use and cached on disk next to this module, without fast-math,
so the result does not depend on the CPU's vector units. A NaN in the data makes the
loss NaN (SEDS's input checks refuse such data first).

Layout of ``theta`` (that of :class:`emds_lab.learning._seds_objective.Layout` for d = 2): the K
prior logits, the K means (2 each), the K Cholesky factors (3 each, tril order, log
diagonal), the K factors L (4 each, row major), the K skew entries.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

LOG_2PI = math.log(2.0 * math.pi)


@njit(cache=True)
def objective_2d(theta, Z, Y, K, margin, scale, rate_cap):  # pragma: no cover - compiled
    w = theta[0:K]
    mu = theta[K:3 * K]
    Cp = theta[3 * K:6 * K]
    Lp = theta[6 * K:10 * K]
    s = theta[10 * K:11 * K]
    wmax = w[0]
    for k in range(1, K):
        wmax = max(wmax, w[k])
    tot = 0.0
    for k in range(K):
        tot += math.exp(w[k] - wmax)
    lse_w = wmax + math.log(tot)
    a = np.empty(K)
    c = np.empty(K)
    ia = np.empty(K)
    ic = np.empty(K)
    b = np.empty(K)
    const = np.empty(K)
    A00 = np.empty(K)
    A01 = np.empty(K)
    A10 = np.empty(K)
    A11 = np.empty(K)
    for k in range(K):
        a[k] = math.exp(Cp[3 * k])
        b[k] = Cp[3 * k + 1]
        c[k] = math.exp(Cp[3 * k + 2])
        ia[k] = 1.0 / a[k]
        ic[k] = 1.0 / c[k]
        const[k] = (w[k] - lse_w) - Cp[3 * k] - Cp[3 * k + 2] - LOG_2PI
        l00, l01, l10, l11 = Lp[4 * k], Lp[4 * k + 1], Lp[4 * k + 2], Lp[4 * k + 3]
        sym01 = -(l00 * l10 + l01 * l11)
        A00[k] = -(l00 * l00 + l01 * l01 + margin)
        A01[k] = sym01 - s[k]
        A10[k] = sym01 + s[k]
        A11[k] = -(l10 * l10 + l11 * l11 + margin)
    U0 = np.empty(K)
    U1 = np.empty(K)
    lk = np.empty(K)
    g = np.empty(K)
    AZ0 = np.empty(K)
    AZ1 = np.empty(K)
    gw = np.zeros(K)
    s0 = np.zeros(K)
    s1 = np.zeros(K)
    M00 = np.zeros(K)
    M10 = np.zeros(K)
    M11 = np.zeros(K)
    G00 = np.zeros(K)
    G01 = np.zeros(K)
    G10 = np.zeros(K)
    G11 = np.zeros(K)
    two_scale = 2.0 * scale
    sse = 0.0
    for i in range(Z.shape[0]):
        z0, z1 = Z[i, 0], Z[i, 1]
        m = -np.inf
        for k in range(K):
            u0 = (z0 - mu[2 * k]) * ia[k]
            u1 = (z1 - mu[2 * k + 1] - b[k] * u0) * ic[k]
            U0[k] = u0
            U1[k] = u1
            lk[k] = const[k] - 0.5 * (u0 * u0 + u1 * u1)
            m = max(m, lk[k])
            AZ0[k] = A00[k] * z0 + A01[k] * z1
            AZ1[k] = A10[k] * z0 + A11[k] * z1
        tot = 0.0
        for k in range(K):
            g[k] = math.exp(lk[k] - m)
            tot += g[k]
        r0 = -Y[i, 0]
        r1 = -Y[i, 1]
        for k in range(K):
            g[k] /= tot
            r0 += g[k] * AZ0[k]
            r1 += g[k] * AZ1[k]
        sse += r0 * r0 + r1 * r1
        gdg = 0.0
        for k in range(K):
            gdg += g[k] * (two_scale * (AZ0[k] * r0 + AZ1[k] * r1))
        for k in range(K):
            dl = g[k] * (two_scale * (AZ0[k] * r0 + AZ1[k] * r1) - gdg)
            gw[k] += dl
            du0, du1 = dl * U0[k], dl * U1[k]
            s0[k] += du0
            s1[k] += du1
            M00[k] += du0 * U0[k]
            M10[k] += du1 * U0[k]
            M11[k] += du1 * U1[k]
            gr0, gr1 = two_scale * (g[k] * r0), two_scale * (g[k] * r1)
            G00[k] += gr0 * z0
            G01[k] += gr0 * z1
            G10[k] += gr1 * z0
            G11[k] += gr1 * z1
    J = scale * sse
    grad = np.empty_like(theta)
    for k in range(K):
        norm = math.sqrt(A00[k] * A00[k] + A01[k] * A01[k] + A10[k] * A10[k]
                         + A11[k] * A11[k])
        excess = max(norm - rate_cap, 0.0) / rate_cap
        J += excess * excess
        pen = 2.0 * excess / (rate_cap * max(norm, 1e-300))
        g00, g01 = G00[k] + pen * A00[k], G01[k] + pen * A01[k]  # dJ/dA_k
        g10, g11 = G10[k] + pen * A10[k], G11[k] + pen * A11[k]
        h00, h01, h11 = 2.0 * g00, g01 + g10, 2.0 * g11  # G + G^T
        m00, m11 = M00[k] - gw[k], M11[k] - gw[k]  # sum_n dl u u^T - gw I
        grad[k] = gw[k]
        grad[K + 2 * k] = s0[k] * ia[k] - b[k] * s1[k] * ia[k] * ic[k]
        grad[K + 2 * k + 1] = s1[k] * ic[k]
        grad[3 * K + 3 * k] = (m00 * ia[k] - b[k] * M10[k] * ia[k] * ic[k]) * a[k]
        grad[3 * K + 3 * k + 1] = M10[k] * ic[k]
        grad[3 * K + 3 * k + 2] = m11 * ic[k] * c[k]
        l00, l01, l10, l11 = Lp[4 * k], Lp[4 * k + 1], Lp[4 * k + 2], Lp[4 * k + 3]
        grad[6 * K + 4 * k] = -(h00 * l00 + h01 * l10)
        grad[6 * K + 4 * k + 1] = -(h00 * l01 + h01 * l11)
        grad[6 * K + 4 * k + 2] = -(h01 * l00 + h11 * l10)
        grad[6 * K + 4 * k + 3] = -(h01 * l01 + h11 * l11)
        grad[10 * K + k] = g10 - g01
    return J, grad
