"""SEDS: Stable Estimator of Dynamical Systems (Khansari-Zadeh & Billard, 2011).

In attractor-centred coordinates ``z = x - x*`` the model is Gaussian mixture
regression with linear experts,

    f(z) = sum_k gamma_k(z) A_k z,   gamma_k(z) = pi_k N(z | mu_k, Sigma_k) / sum_j (...)

i.e. ``b_k = -A_k x*`` in world coordinates. Each ``A_k`` is parameterised as
``A_k = -(L_k L_k^T + margin I) + (S_k - S_k^T)`` (``S_k`` strictly lower
triangular), so ``A_k + A_k^T`` is negative definite for every parameter value
and ``V(z) = |z|^2`` decreases along every trajectory: ``z . f(z) <= -margin |z|^2``.
Global asymptotic stability at x* therefore holds by construction, whatever the
optimiser returns.

Objective: the SEDS *MSE* variant, mean squared velocity error normalised by the
mean squared demonstrated speed, minimised with ``scipy.optimize.minimize``
(L-BFGS-B, analytic gradient) over all mixture and expert parameters
(priors as soft-max logits, ``Sigma_k = C_k C_k^T`` with log-diagonal Cholesky
factors). Initialisation: a scikit-learn ``GaussianMixture`` over ``[z; xdot]``,
whose regression matrices ``Sigma_xdot,z Sigma_zz^-1`` are projected onto the
stable set. The number of components comes from ``n_components`` or, when it
is None, from the lowest BIC of that joint mixture for 1..``max_components``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import solve_triangular
from scipy.optimize import minimize
from scipy.special import logsumexp
from sklearn.mixture import GaussianMixture
from threadpoolctl import threadpool_limits

from ._od_base import LearnedOD, check_xy, end_points_mean
from .artifacts import require

log = logging.getLogger(__name__)

__all__ = ["SEDS", "select_n_components"]


@dataclass
class _Layout:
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


def _unpack(theta: np.ndarray, lay: _Layout, margin: float):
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


def _log_resp(Z: np.ndarray, w: np.ndarray, mu: np.ndarray, C: np.ndarray):
    """Log joint l (n, K), whitened residuals U (K, n, d)."""
    K, d = mu.shape
    logpi = w - logsumexp(w)
    U = np.empty((K, Z.shape[0], d))
    l = np.empty((Z.shape[0], K))
    for k in range(K):
        U[k] = solve_triangular(C[k], (Z - mu[k]).T, lower=True).T
        logdet = np.sum(np.log(np.diag(C[k])))
        l[:, k] = logpi[k] - 0.5 * np.sum(U[k] ** 2, axis=1) - logdet - 0.5 * d * np.log(2 * np.pi)
    return l, U


def _objective(theta, Z, Y, lay: _Layout, margin: float, scale: float):
    """Normalised MSE and its gradient with respect to theta."""
    K, d = lay.K, lay.d
    w, mu, C, L, A = _unpack(theta, lay, margin)
    l, U = _log_resp(Z, w, mu, C)
    g = np.exp(l - logsumexp(l, axis=1, keepdims=True))  # (n, K)
    AZ = np.einsum("kij,nj->nki", A, Z)  # (n, K, d)
    F = np.einsum("nk,nki->ni", g, AZ)
    R = F - Y
    J = scale * np.sum(R * R)
    dg = 2.0 * scale * np.einsum("ni,nki->nk", R, AZ)
    dl = g * (dg - np.sum(g * dg, axis=1, keepdims=True))
    grad = np.zeros_like(theta)
    gw = dl.sum(axis=0)
    gmu = np.empty((K, d))
    gC = np.empty((K, len(lay.tril[0])))
    gL = np.empty((K, d, d))
    gS = np.empty((K, len(lay.stril[0])))
    for k in range(K):
        Ck_T = C[k].T
        gmu[k] = solve_triangular(Ck_T, U[k].T @ dl[:, k], lower=False)
        Mk = (U[k] * dl[:, k, None]).T @ U[k] - dl[:, k].sum() * np.eye(d)
        GC = solve_triangular(Ck_T, Mk, lower=False)
        GC[np.diag_indices(d)] *= np.diag(C[k])  # log-diagonal chain rule
        gC[k] = GC[lay.tril]
        GA = 2.0 * scale * (R * g[:, k, None]).T @ Z
        gL[k] = -(GA + GA.T) @ L[k]
        gS[k] = (GA - GA.T)[lay.stril]
    grad[lay.slices["w"]] = gw
    grad[lay.slices["mu"]] = gmu.ravel()
    grad[lay.slices["C"]] = gC.ravel()
    grad[lay.slices["L"]] = gL.ravel()
    grad[lay.slices["S"]] = gS.ravel()
    return J, grad


def select_n_components(
    Z: np.ndarray, Y: np.ndarray, max_components: int, rng: np.random.Generator
) -> tuple[int, list[float]]:
    """Number of components with the lowest BIC of a GaussianMixture over ``[z; xdot]``.

    Returns
    -------
    n_components : int
    bic : list of float
        BIC for 1..max_components.
    """
    data = np.hstack([Z, Y])
    bics = []
    for k in range(1, max_components + 1):
        gm = GaussianMixture(k, covariance_type="full", reg_covar=1e-6,
                             random_state=int(rng.integers(2**31 - 1))).fit(data)
        bics.append(float(gm.bic(data)))
    return int(np.argmin(bics)) + 1, bics


class SEDS(LearnedOD):
    """Globally stable GMM-based dynamics (see the module docstring).

    Parameters
    ----------
    n_components : int, optional
        Number of Gaussians; None chooses by BIC in 1..max_components.
    max_components : int
    attractor_init : array, shape (d,), optional
        x* used for fitting. None: mean of the demonstrations' last points.
    margin : float
        Smallest eigenvalue of ``-(A_k + A_k^T)/2`` (1/s).
    max_iter : int
        L-BFGS-B iterations.
    reg_covar : float
        Covariance regularisation of the GaussianMixture initialisation.
    random_state : int, optional
        Seed for the initialisation (or pass ``rng`` to :meth:`fit`).

    Attributes
    ----------
    priors_ : array, shape (K,)
    means_ : array, shape (K, d)
        Component means in attractor-centred coordinates.
    covariances_ : array, shape (K, d, d)
    A_ : array, shape (K, d, d)
    attractor_ : array, shape (d,)
    n_components_ : int
    bic_ : list of float or None
    loss_ : float
        Final normalised MSE.
    n_iter_ : int
    """

    kind = "seds"

    def __init__(
        self,
        n_components: int | None = None,
        max_components: int = 6,
        attractor_init: np.ndarray | None = None,
        margin: float = 1e-3,
        max_iter: int = 500,
        reg_covar: float = 1e-6,
        random_state: int | None = 0,
    ) -> None:
        self.n_components = n_components
        self.max_components = max_components
        self.attractor_init = attractor_init
        self.margin = margin
        self.max_iter = max_iter
        self.reg_covar = reg_covar
        self.random_state = random_state

    def fit(
        self,
        X: np.ndarray,
        Xdot: np.ndarray,
        groups: np.ndarray | None = None,
        rng: np.random.Generator | None = None,
    ) -> "SEDS":
        """Fit on stacked demonstration points.

        Parameters
        ----------
        X, Xdot : array, shape (n, d)
        groups : array, shape (n,), optional
            Demonstration ids (used to locate the attractor).
        rng : numpy.random.Generator, optional
            Overrides ``random_state`` for the initialisation.
        """
        X, Xdot, groups = check_xy(X, Xdot, groups)
        if not self.margin > 0:
            raise ValueError(f"margin must be positive, got {self.margin}")
        # The products here are tiny (d <= 3): multi-threaded BLAS only adds overhead (10x
        # slower fits were measured on a loaded 2-core machine).
        with threadpool_limits(limits=1, user_api="blas"):
            return self._fit(X, Xdot, groups, rng)

    def _fit(self, X, Xdot, groups, rng) -> "SEDS":
        rng = rng if rng is not None else np.random.default_rng(self.random_state)
        n, d = X.shape
        self.dim = d
        if self.attractor_init is None:
            x_star = end_points_mean(X, groups)
        else:
            x_star = np.asarray(self.attractor_init, dtype=float).reshape(-1)
            if x_star.shape != (d,):
                raise ValueError(f"attractor_init must have shape ({d},), got {x_star.shape}")
        Z = X - x_star
        self.bic_ = None
        if self.n_components is None:
            K, self.bic_ = select_n_components(Z, Xdot, self.max_components, rng)
        else:
            K = int(self.n_components)
            if K < 1:
                raise ValueError(f"n_components must be >= 1 or None, got {self.n_components}")
        lay = _Layout(K, d)
        theta0 = self._initial_theta(Z, Xdot, lay, rng)
        scale = 1.0 / (n * max(np.mean(np.sum(Xdot**2, axis=1)), 1e-300))
        res = minimize(_objective, theta0, args=(Z, Xdot, lay, self.margin, scale), jac=True,
                       method="L-BFGS-B", options={"maxiter": int(self.max_iter)})
        w, mu, C, _, A = _unpack(res.x, lay, self.margin)
        self.priors_ = np.exp(w - logsumexp(w))
        self.means_ = mu
        self.chol_ = C
        self.covariances_ = C @ C.transpose(0, 2, 1)
        self.A_ = A
        self.attractor_ = x_star
        self.n_components_ = K
        self.loss_ = float(res.fun)
        self.n_iter_ = int(res.nit)
        self._prepare()
        log.info("SEDS K=%d fitted: normalised MSE %.4g after %d iterations (%s)",
                 K, res.fun, res.nit, res.message)
        return self

    def _initial_theta(self, Z, Y, lay: _Layout, rng: np.random.Generator) -> np.ndarray:
        K, d = lay.K, lay.d
        gm = GaussianMixture(K, covariance_type="full", reg_covar=self.reg_covar,
                             random_state=int(rng.integers(2**31 - 1))).fit(np.hstack([Z, Y]))
        theta = np.zeros(lay.size)
        w = np.log(np.maximum(gm.weights_, 1e-12))
        mu = gm.means_[:, :d]
        Cp = np.empty((K, len(lay.tril[0])))
        Lp = np.empty((K, d, d))
        Sp = np.empty((K, len(lay.stril[0])))
        for k in range(K):
            cov = gm.covariances_[k]
            Sxx, Syx = cov[:d, :d], cov[d:, :d]
            C = np.linalg.cholesky(Sxx)
            C[np.diag_indices(d)] = np.log(np.diag(C))
            Cp[k] = C[lay.tril]
            Ak = np.linalg.solve(Sxx.T, Syx.T).T
            sym, skew = 0.5 * (Ak + Ak.T), 0.5 * (Ak - Ak.T)
            ev, V = np.linalg.eigh(-sym - self.margin * np.eye(d))
            Lp[k] = V * np.sqrt(np.maximum(ev, 1e-6))
            Sp[k] = skew[lay.stril]
        theta[lay.slices["w"]] = w
        theta[lay.slices["mu"]] = mu.ravel()
        theta[lay.slices["C"]] = Cp.ravel()
        theta[lay.slices["L"]] = Lp.ravel()
        theta[lay.slices["S"]] = Sp.ravel()
        return theta

    def _prepare(self) -> None:
        """Cache the inverse Cholesky factors and log normalisers used by predict."""
        d = self.means_.shape[1]
        self._chol_inv = np.linalg.inv(self.chol_)
        logdet = np.sum(np.log(np.diagonal(self.chol_, axis1=1, axis2=2)), axis=1)
        self._log_norm = np.log(self.priors_) - logdet - 0.5 * d * np.log(2 * np.pi)

    def responsibilities(self, Z: np.ndarray) -> np.ndarray:
        """gamma_k(z), shape (n, K), for attractor-centred points Z (n, d)."""
        if not hasattr(self, "_chol_inv"):
            self._prepare()
        E = Z[None, :, :] - self.means_[:, None, :]
        U = np.einsum("kij,knj->kni", self._chol_inv, E)
        logp = self._log_norm[:, None] - 0.5 * np.einsum("kni,kni->kn", U, U)
        logp -= logp.max(axis=0, keepdims=True)
        g = np.exp(logp)
        return (g / g.sum(axis=0, keepdims=True)).T

    def _velocity(self, Z: np.ndarray) -> np.ndarray:
        g = self.responsibilities(Z)
        return np.einsum("nk,kij,nj->ni", g, self.A_, Z)

    def get_state(self) -> tuple[str, dict[str, Any], dict[str, np.ndarray]]:
        """``(kind, params, arrays)`` for :func:`~emds_lab.learning.artifacts.save_artifact`."""
        self._check_fitted()
        params = {
            "n_components": self.n_components_, "margin": float(self.margin),
            "max_iter": int(self.max_iter), "reg_covar": float(self.reg_covar),
            "loss": self.loss_, "n_iter": self.n_iter_, "bic": self.bic_,
        }
        arrays = {"priors": self.priors_, "means": self.means_, "chol": self.chol_,
                  "A": self.A_, "attractor": self.attractor_}
        return self.kind, params, arrays

    @classmethod
    def from_state(cls, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> "SEDS":
        """Rebuild a fitted model from :meth:`get_state` output (bit-identical)."""
        require(arrays, ["priors", "means", "chol", "A", "attractor"], cls.kind)
        model = cls(n_components=params.get("n_components"), margin=params.get("margin", 1e-3),
                    max_iter=params.get("max_iter", 500), reg_covar=params.get("reg_covar", 1e-6))
        model.priors_ = np.array(arrays["priors"], dtype=float)
        model.means_ = np.array(arrays["means"], dtype=float)
        model.chol_ = np.array(arrays["chol"], dtype=float)
        model.covariances_ = model.chol_ @ model.chol_.transpose(0, 2, 1)
        model.A_ = np.array(arrays["A"], dtype=float)
        model.attractor_ = np.array(arrays["attractor"], dtype=float)
        model.dim = model.means_.shape[1]
        model.n_components_ = model.priors_.shape[0]
        model.loss_ = params.get("loss")
        model.n_iter_ = params.get("n_iter")
        model.bic_ = params.get("bic")
        model._prepare()
        return model
