"""The EM of scikit-learn's ``GaussianMixture`` (full covariances, k-means start), lean.

SEDS starts every optimisation from a Gaussian mixture over ``[z; xdot]``: 18-21 of
them per fit on the handwriting shapes, a third of its time. ``GaussianMixture.fit``
spends most of that in per-call validation, array-API dispatch and scipy's wrappers,
on arrays of 150-800 points in 4 dimensions. :func:`gaussian_mixture` runs the same
algorithm, operation for operation: the same k-means labels (scikit-learn's ``KMeans``,
seeded the same way), the same M-step (``nk`` with scikit-learn's ``10 eps``, the
per-component covariances and their regularised diagonal), the same Cholesky factors
of the precisions (LAPACK ``potrf`` and ``trtrs``, as scipy calls them), the same
log-sum-exp and the same stopping rule (change of the mean log-likelihood below
``tol``). With scikit-learn 1.9.1 the weights, means and covariances are bit-identical
to ``GaussianMixture(K, covariance_type="full", reg_covar=..., random_state=seed)
.fit(X)`` (``tests/learning/test_gmm.py``), without the per-call overhead.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dpotrf, dtrtrs
from sklearn.cluster import KMeans

__all__ = ["gaussian_mixture"]


def _logsumexp_rows(a: np.ndarray) -> np.ndarray:
    """scikit-learn's ``_logsumexp(a, axis=1)`` (``utils._array_api``), step for step."""
    amax = a.max(axis=1, keepdims=True)
    at_max = a == amax
    a = a.copy()
    a[at_max] = -np.inf
    m = at_max.astype(a.dtype).sum(axis=1, keepdims=True)
    shift = np.where(np.isfinite(amax), amax, 0)
    s = np.exp(a - shift).sum(axis=1, keepdims=True)
    s = np.where(s == 0, s, s / m)
    return np.squeeze(np.log1p(s) + np.log(m) + amax, axis=1)


def gaussian_mixture(X: np.ndarray, n_components: int, reg_covar: float, seed: int,
                     tol: float = 1e-3, max_iter: int = 100
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(weights (K,), means (K, D), covariances (K, D, D))`` of the mixture
    ``GaussianMixture(K, covariance_type="full", reg_covar=reg_covar, tol=tol,
    max_iter=max_iter, random_state=seed).fit(X)`` would give (see the module docstring).

    Raises ValueError when there are fewer points than components or a component's
    covariance is not positive definite (as ``GaussianMixture`` does)."""
    X = np.ascontiguousarray(X, dtype=float)
    n, D = X.shape
    K = int(n_components)
    if not 1 <= K <= n:
        raise ValueError(f"gaussian_mixture: need 1 <= n_components <= n_samples, got "
                         f"n_components = {K}, n_samples = {n}")
    labels = KMeans(n_clusters=K, n_init=1,
                    random_state=np.random.RandomState(seed)).fit(X).labels_
    resp = np.zeros((n, K))
    resp[np.arange(n), labels] = 1.0
    eye = np.eye(D)
    eps10 = 10 * np.finfo(float).eps

    def m_step(resp):
        nk = resp.sum(axis=0) + eps10
        means = (resp.T @ X) / nk[:, None]
        cov = np.empty((K, D, D))
        for k in range(K):
            diff = X - means[k, :]
            cov[k] = ((resp[:, k] * diff.T) @ diff) / nk[k]
            cov[k].flat[:D * D:D + 1] += reg_covar
        return nk, means, cov

    def precision_cholesky(cov):
        P = np.empty_like(cov)
        for k in range(K):
            c, info = dpotrf(cov[k], lower=1, clean=1)
            if info != 0:
                raise ValueError(f"gaussian_mixture: component {k}'s covariance is not "
                                 f"positive definite (collapsed points); increase "
                                 f"reg_covar or lower n_components")
            # scipy's solve_triangular on a Fortran-ordered factor: trtrs as it is
            x, info = dtrtrs(np.asfortranarray(c), eye, lower=1, trans=0, unitdiag=0)
            P[k] = x.T
        return P

    nk, means, cov = m_step(resp)
    weights = nk / n
    P = precision_cholesky(cov)
    c0 = D * math.log(2 * math.pi)
    lower = -np.inf
    for _ in range(int(max_iter)):
        prev = lower
        log_det = np.log(P.reshape(K, -1)[:, ::D + 1]).sum(axis=1)
        sq = np.empty((n, K))
        for k in range(K):
            y = (X @ P[k]) - (means[k] @ P[k])
            sq[:, k] = np.square(y).sum(axis=1)
        weighted = (-0.5 * (c0 + sq) + log_det) + np.log(weights)
        log_norm = _logsumexp_rows(weighted)
        with np.errstate(under="ignore"):
            log_resp = weighted - log_norm[:, None]
        weights, means, cov = m_step(np.exp(log_resp))
        weights = weights / weights.sum()
        P = precision_cholesky(cov)
        lower = log_norm.mean()
        if abs(lower - prev) < tol:
            break
    return weights, means, cov
