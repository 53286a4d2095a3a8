"""The posterior mean of :class:`emds_lab.learning.gp.IncrementalGP`, compiled (numba).

:func:`posterior_mean` computes ``signal_std^2 sum_j exp(-|x / l - b_j|^2 / 2) alpha_j``
over the support points ``b_j = x_j / l`` in one loop per query point, skipping the
terms whose exponent is below ``-CUT`` (a kernel value below ``exp(-40)``, 4.2e-18, of
the signal variance). numpy's form evaluates the whole cross-kernel, one pass of memory
per operation, and the exponential of every entry; with GP-MDS's short length scales
most support points are many length scales from a query, and their terms are skipped.
Compiled on first use and cached on disk next to this module, without fast-math.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

CUT = 40.0  # terms with |x / l - b|^2 / 2 above this are skipped (kernel < 4.2e-18)


@njit(cache=True)
def posterior_mean(X, Bs, alpha, length_scale, s2):  # pragma: no cover - compiled
    if X.shape[1] == 2 and alpha.shape[1] == 2:
        return _mean_2in_2out(X, Bs, alpha, length_scale, s2)
    n, d = X.shape
    m, p = alpha.shape
    out = np.empty((n, p))
    a = np.empty(d)
    acc = np.empty(p)
    for i in range(n):
        for t in range(d):
            a[t] = X[i, t] / length_scale
        acc[:] = 0.0
        for j in range(m):
            e = 0.0
            for t in range(d):
                diff = a[t] - Bs[j, t]
                e += diff * diff
            e *= 0.5
            if e < CUT:
                k = math.exp(-e)
                for c in range(p):
                    acc[c] += k * alpha[j, c]
        for c in range(p):
            out[i, c] = acc[c] * s2
    return out


@njit(cache=True)
def _mean_2in_2out(X, Bs, alpha, length_scale, s2):  # pragma: no cover - compiled
    """:func:`posterior_mean` written out for 2 inputs and 2 outputs (GP-MDS in 2-D)."""
    n, m = X.shape[0], Bs.shape[0]
    out = np.empty((n, 2))
    for i in range(n):
        a0, a1 = X[i, 0] / length_scale, X[i, 1] / length_scale
        o0 = 0.0
        o1 = 0.0
        for j in range(m):
            d0, d1 = a0 - Bs[j, 0], a1 - Bs[j, 1]
            e = 0.5 * (d0 * d0 + d1 * d1)
            if e < CUT:
                k = math.exp(-e)
                o0 += k * alpha[j, 0]
                o1 += k * alpha[j, 1]
        out[i, 0] = o0 * s2
        out[i, 1] = o1 * s2
    return out
