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

Units: the fit runs on standardised data, ``z / L`` and ``xdot T / L`` (L the RMS
distance to x*, T = L / RMS speed, see :mod:`._od_base`), so the result does not depend
on the length or time unit of the data; ``margin="auto"`` is ``AUTO_MARGIN / T``.

Objective: the SEDS *MSE* variant, mean squared velocity error normalised by the
mean squared demonstrated speed, plus a penalty on ``|A_k|_F`` above a rate cap
(``max_rate / T`` and ``0.5 / dt`` with dt the demonstrations' sampling step, so a
rollout at that step cannot blow up), minimised by L-BFGS-B with the analytic gradient
(:mod:`._seds_objective`; in 2-D compiled; scipy's routine, driven by
:func:`._lbfgsb.minimize_lbfgsb`: the iterates of
``scipy.optimize.minimize``) over all mixture and expert parameters
(priors as soft-max logits, ``Sigma_k = C_k C_k^T`` with log-diagonal Cholesky
factors). Bounds keep the numerics sound for any K on any finite data: the
Cholesky diagonals stay in ``[sqrt(reg_covar), 10]`` L (no singular covariance)
and the means within the data's bounding box grown by L. Initialisation: a Gaussian
mixture over ``[z; xdot]`` (scikit-learn's ``GaussianMixture`` EM, run by
:func:`._gmm.gaussian_mixture`: the same mixture), whose regression matrices
``Sigma_xdot,z Sigma_zz^-1`` are projected onto the stable set. The number of
components comes from ``n_components`` or, when it is None, from held-out
demonstrations: for K in 1..``max_components``, the mean normalised velocity error
on each left-out demonstration (leave-demonstrations-out, at most 3 folds; 3 random
point folds without groups; the search stops once two more components do not help);
the smallest K within 2 % of the best wins. The final fit optimises ``n_init`` starts
and keeps the one whose explicit-Euler rollouts from the training demonstrations' starts
follow them most closely (DTW): fits of nearly one loss can differ in a slow stretch that
rollouts linger in.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from ._gmm import gaussian_mixture
from ._lbfgsb import minimize_lbfgsb
from ._od_base import (
    LearnedOD,
    attractor_from,
    check_xy,
    data_scales,
    sampling_step,
    standardise,
    unit_free,
)
from ._seds_objective import Layout, box_bounds, log_resp, lse, objective, unpack
from .artifacts import ArtifactError, check_param, check_shape
from .convergence import guard_converges
from .metrics import dtw_sum
from .stable_linear import resolve_margin

log = logging.getLogger(__name__)

__all__ = ["SEDS"]

#: The default contraction margin in units of 1 / T: a smaller one lets the field follow
#: motions that pass the attractor at a distance more closely, a larger one keeps rollouts
#: from lingering where the field is slow (chosen on the development data: the synthetic
#: handwriting shapes and a third of the LASA shapes, ``emds_lab.bench.lasa_dsopt.DEV``).
AUTO_MARGIN = 0.15
FTOL = 1e-7  # L-BFGS-B: stop when the loss improves by less than this fraction per step
_SELECT_ITER = 60  # L-BFGS-B iterations of each fit while choosing K
_SELECT_POINTS = 150  # training points (at most, evenly spaced) of each fit while choosing K
_SELECT_TOLERANCE = 0.02  # K: the smallest within this fraction of the least held-out error
_ROLLOUT_LENGTH = 6  # rollouts scoring the starts: at most this many times a demonstration
_STOP_SPEED = 1e-3  # ... ending once slower than this (units of the RMS demonstrated speed)


def _folds(groups: np.ndarray | None, n: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Held-out row masks: the demonstrations in at most 3 folds, or 3 random point folds."""
    if groups is not None and len(set(groups.tolist())) >= 2:
        ids = list(dict.fromkeys(groups.tolist()))
        chunks = np.array_split(np.arange(len(ids)), min(len(ids), 3))
        return [np.isin(groups, [ids[i] for i in c]) for c in chunks]
    perm = rng.permutation(n)
    return [np.isin(np.arange(n), c) for c in np.array_split(perm, 3)]


def _field(theta: np.ndarray, lay: Layout, m_std: float):
    """The velocity field of parameters ``theta`` (standardised units): (n, d) -> (n, d)."""
    w, mu, C, _, A = unpack(theta, lay, m_std)

    def field(Z: np.ndarray) -> np.ndarray:
        l, _, _ = log_resp(Z, w, mu, C)
        g = np.exp(l - lse(l, axis=1, keepdims=True))
        return np.einsum("nk,kij,nj->ni", g, A, Z)
    return field


def _rollout_score(field, Zs: np.ndarray, groups: np.ndarray, h: float) -> float:
    """Sum over the demonstrations of the DTW distance (:func:`.metrics.dtw_sum`, every
    2nd point of both) between each demonstration and the explicit-Euler rollout at step
    ``h`` from its start, until the speed stays under ``_STOP_SPEED`` for 4 steps or for
    ``_ROLLOUT_LENGTH`` times the longest demonstration's number of samples."""
    demos = [Zs[groups == i] for i in dict.fromkeys(groups.tolist())]
    X = np.array([d[0] for d in demos])
    traj, slow = [X], np.zeros(len(demos), dtype=int)
    end = np.full(len(demos), _ROLLOUT_LENGTH * max(len(d) for d in demos) + 1)
    for k in range(1, int(end.max())):
        V = field(X)
        X = X + h * V
        traj.append(X)
        slow = np.where(np.linalg.norm(V, axis=1) < _STOP_SPEED, slow + 1, 0)
        end = np.where((slow >= 4) & (end > k + 1), k + 1, end)
        if np.all(end <= k + 1):
            break
    traj = np.array(traj)
    return float(sum(dtw_sum(traj[: end[j]:2, j], d[::2]) for j, d in enumerate(demos)))


class SEDS(LearnedOD):
    """Globally stable GMM-based dynamics (see the module docstring).

    Parameters
    ----------
    n_components : int, optional
        Number of Gaussians; None chooses by held-out demonstrations in 1..max_components.
    max_components : int
    attractor_init : array, shape (d,), optional
        x* used for fitting. None: mean of the demonstrations' last points.
    margin : float or "auto"
        Smallest eigenvalue of ``-(A_k + A_k^T)/2`` (1/s); "auto": ``AUTO_MARGIN / T``.
    max_iter : int
        L-BFGS-B iterations.
    reg_covar : float
        Variance floor of the components, in units of L^2 (standardised data).
    max_rate : float
        Cap on ``|A_k|_F`` in units of 1/T (soft, by penalty).
    random_state : int, optional
        Seed for the initialisation (or pass ``rng`` to :meth:`fit`).
    n_init : int
        Initialisations of the final fit (Gaussian-mixture starts); each is optimised to
        ``max_iter``, and the one whose rollouts follow the training demonstrations most
        closely is kept (without ``groups``: the lowest training loss).

    Attributes
    ----------
    priors_ : array, shape (K,)
    means_ : array, shape (K, d)
        Component means in attractor-centred coordinates.
    covariances_ : array, shape (K, d, d)
    A_ : array, shape (K, d, d)
    attractor_ : array, shape (d,)
    n_components_ : int
    cv_errors_ : list of float or None
        Held-out normalised velocity error for K = 1..max_components (when chosen).
    margin_ : float
    rate_cap_ : float
        The cap on ``|A_k|_F`` used (1/s).
    length_scale_, time_scale_ : float
    loss_ : float
        Final normalised MSE (standardised units).
    n_iter_ : int
    n_features_in_ : int
    converged_ : float or None
        Fraction of the starts of :func:`.convergence.guard_converges` (explicit Euler at
        the demonstrations' sampling step) that reach the attractor; None without groups.
    """

    kind = "seds"

    def __init__(
        self,
        n_components: int | None = None,
        max_components: int = 6,
        attractor_init: np.ndarray | None = None,
        margin: float | str = "auto",
        max_iter: int = 500,
        reg_covar: float = 1e-3,
        max_rate: float = 20.0,
        random_state: int | None = 0,
        n_init: int = 3,
    ) -> None:
        self.n_components = n_components
        self.max_components = max_components
        self.attractor_init = attractor_init
        self.margin = margin
        self.max_iter = max_iter
        self.reg_covar = reg_covar
        self.max_rate = max_rate
        self.random_state = random_state
        self.n_init = n_init

    def fit(
        self,
        X: np.ndarray,
        y: np.ndarray,
        groups: np.ndarray | None = None,
        rng: np.random.Generator | None = None,
    ) -> "SEDS":
        """Fit on stacked demonstration points.

        Parameters
        ----------
        X : array, shape (n, d)
            Positions.
        y : array, shape (n, d)
            Velocities at X.
        groups : array, shape (n,), optional
            Demonstration ids (locate the attractor, choose K, estimate the sampling step).
        rng : numpy.random.Generator, optional
            Overrides ``random_state`` for the initialisation.
        """
        X, Xdot, groups = check_xy(X, y, groups, name_y="y")
        for name in ("reg_covar", "max_rate"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")
        if self.n_components is not None and not int(self.n_components) >= 1:
            raise ValueError(f"n_components must be >= 1 or None, got {self.n_components}")
        for name in ("n_init", "max_iter"):  # counts: 0, -5, 2.5 or "x" would run silently
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 1):
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        if not int(self.max_components) >= 1:
            raise ValueError(f"max_components must be >= 1, got {self.max_components}")
        # The products here are tiny (d <= 3): multi-threaded BLAS only adds overhead.
        # KMeans (the mixtures' initialisation) runs OpenMP threads: limited too (the same
        # result).
        with threadpool_limits(limits=1):
            return self._fit(X, Xdot, groups, rng)

    def _fit(self, X, Xdot, groups, rng) -> "SEDS":
        rng = rng if rng is not None else np.random.default_rng(self.random_state)
        n, d = X.shape
        x_star = attractor_from(self.attractor_init, X, groups)
        Z = X - x_star
        Ls, T = data_scales(Z, Xdot)
        margin = resolve_margin(self.margin, T, AUTO_MARGIN)
        dt = sampling_step(X, Xdot, groups)
        cap_std = unit_free(float(self.max_rate) if not dt else
                            min(float(self.max_rate), 0.5 * T / dt))
        Zs, Ys = standardise(Z, Ls), standardise(Xdot, Ls / T)
        m_std = unit_free(margin * T)
        self.cv_errors_ = None
        if self.n_components is None:
            K, self.cv_errors_ = self._select_k(Zs, Ys, groups, m_std, cap_std, rng)
        else:
            K = int(self.n_components)
        K = max(1, min(K, n // (2 * d + 1)))
        res, lay = self._optimise_best_of(Zs, Ys, K, m_std, cap_std, rng, groups,
                                          unit_free(dt / T) if dt else None)
        w, mu, C, _, A = unpack(res.x, lay, m_std)
        self.priors_ = np.exp(w - lse(w))
        self.means_ = mu * Ls
        self.chol_ = C * Ls
        self.covariances_ = self.chol_ @ self.chol_.transpose(0, 2, 1)
        self.A_ = A / T
        self.attractor_ = x_star
        self.n_features_in_ = d
        self.n_components_ = K
        self.margin_ = margin
        self.rate_cap_ = cap_std / T
        self.length_scale_, self.time_scale_ = Ls, T
        self.loss_ = float(res.fun)
        self.n_iter_ = int(res.nit)
        self._prepare()
        self.converged_ = None if not dt else guard_converges(
            self, X, groups, dt, attractor=x_star).fraction
        log.info("SEDS K=%d fitted: normalised MSE %.4g after %d iterations (%s)",
                 K, res.fun, res.nit, res.message)
        return self

    def _optimise_best_of(self, Zs, Ys, K, m_std, cap_std, rng, groups=None, h=None):
        """The final fit: ``n_init`` initialisations run for ``_SELECT_ITER`` iterations
        each, each continued to ``max_iter``; kept: the one whose rollouts from the
        training demonstrations' starts follow them most closely (:func:`_rollout_score`,
        with ``groups`` and the sampling step ``h``; fits of one loss can differ in a slow
        stretch that rollouts linger in), else the lowest training loss. The first start
        is the whole fit of ``n_init=1``, so more starts never score worse."""
        starts = [self._optimise(Zs, Ys, K, m_std, cap_std, min(int(self.max_iter),
                                                                 _SELECT_ITER), rng)
                  for _ in range(max(1, int(self.n_init)))]
        fits = [self._continue(Zs, Ys, m_std, cap_std, rng, *st) for st in starts]
        if len(fits) == 1:
            return fits[0]
        if groups is None or not h:
            return min(fits, key=lambda r: r[0].fun)
        scores = [_rollout_score(_field(res.x, lay, m_std), Zs, groups, h) for res, lay in fits]
        return fits[int(np.argmin(scores))]

    def _continue(self, Zs, Ys, m_std, cap_std, rng, res, lay):
        """``res`` continued to ``max_iter`` iterations in all, if the cap stopped it."""
        used = int(res.nit)
        if used < int(self.max_iter) and res.status == 1:  # stopped by the iteration cap
            res, lay = self._optimise(Zs, Ys, lay.K, m_std, cap_std, int(self.max_iter) - used,
                                      rng, theta0=res.x)
            res.nit = int(res.nit) + used
        return res, lay

    def _optimise(self, Zs, Ys, K, m_std, cap_std, max_iter, rng, theta0=None):
        lay = Layout(K, Zs.shape[1])
        bounds = box_bounds(lay, Zs, float(self.reg_covar))
        if theta0 is None:
            theta0 = self._initial_theta(Zs, Ys, lay, m_std, rng)
        theta0 = np.clip(theta0, [b[0] if b[0] is not None else -np.inf for b in bounds],
                         [b[1] if b[1] is not None else np.inf for b in bounds])
        scale = 1.0 / (Zs.shape[0] * max(np.mean(np.sum(Ys**2, axis=1)), 1e-300))
        res = minimize_lbfgsb(objective, theta0, (Zs, Ys, lay, m_std, scale, cap_std),
                              bounds, max_iter, FTOL)
        return res, lay

    def _select_k(self, Zs, Ys, groups, m_std, cap_std, rng) -> tuple[int, list[float]]:
        """K with the lowest held-out error (smallest within 2 % of the best)."""
        folds = _folds(groups, Zs.shape[0], rng)
        errors = []
        for K in range(1, int(self.max_components) + 1):
            fold_err = []
            for test in folds:
                train = np.flatnonzero(~test)
                train = train[:: max(1, len(train) // _SELECT_POINTS)]  # cap the cost
                Kf = max(1, min(K, len(train) // (2 * Zs.shape[1] + 1)))
                res, lay = self._optimise(Zs[train], Ys[train], Kf, m_std, cap_std,
                                          min(int(self.max_iter), _SELECT_ITER), rng)
                F = _field(res.x, lay, m_std)(Zs[test])
                fold_err.append(float(np.sum((F - Ys[test]) ** 2) / np.sum(Ys[test] ** 2)))
            errors.append(float(np.mean(fold_err)))
            if len(errors) >= 3 and min(errors[-2:]) > min(errors) * (1 + _SELECT_TOLERANCE):
                break  # two more components did not help: stop searching
        best = min(errors)
        K = next(k for k, e in enumerate(errors, 1) if e <= (1 + _SELECT_TOLERANCE) * best + 1e-6)
        log.info("SEDS: held-out errors per K %s -> K = %d",
                 [round(e, 4) for e in errors], K)
        return K, errors

    def _initial_theta(self, Z, Y, lay: Layout, m_std: float,
                       rng: np.random.Generator) -> np.ndarray:
        K, d = lay.K, lay.d
        weights, means, covariances = gaussian_mixture(
            np.hstack([Z, Y]), K, float(self.reg_covar), int(rng.integers(2**31 - 1)))
        theta = np.zeros(lay.size)
        w = np.log(np.maximum(weights, 1e-12))
        mu = means[:, :d]
        Cp = np.empty((K, len(lay.tril[0])))
        Lp = np.empty((K, d, d))
        Sp = np.empty((K, len(lay.stril[0])))
        for k in range(K):
            cov = covariances[k]
            Sxx, Syx = cov[:d, :d], cov[d:, :d]
            C = np.linalg.cholesky(Sxx + float(self.reg_covar) * np.eye(d))
            C[np.diag_indices(d)] = np.log(np.diag(C))
            Cp[k] = C[lay.tril]
            Ak = np.linalg.lstsq(Sxx.T + float(self.reg_covar) * np.eye(d), Syx.T,
                                 rcond=None)[0].T
            sym, skew = 0.5 * (Ak + Ak.T), 0.5 * (Ak - Ak.T)
            ev, V = np.linalg.eigh(-sym - m_std * np.eye(d))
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
            "n_components": self.n_components_, "max_components": int(self.max_components),
            "margin": self.margin if isinstance(self.margin, str) else float(self.margin),
            "margin_fitted": float(self.margin_), "rate_cap": float(self.rate_cap_),
            "max_iter": int(self.max_iter), "reg_covar": float(self.reg_covar),
            "max_rate": float(self.max_rate), "loss": self.loss_, "n_iter": self.n_iter_,
            "n_init": int(self.n_init),
            "cv_errors": self.cv_errors_, "length_scale": float(self.length_scale_),
            "time_scale": float(self.time_scale_),
        }
        arrays = {"priors": self.priors_, "means": self.means_, "chol": self.chol_,
                  "A": self.A_, "attractor": self.attractor_}
        return self.kind, params, arrays

    @classmethod
    def from_state(cls, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> "SEDS":
        """Rebuild a fitted model from :meth:`get_state` output (bit-identical), validated:
        finite arrays of consistent shapes, positive priors summing to 1, lower-triangular
        Cholesky factors with a positive diagonal, every ``A_k + A_k^T`` negative definite."""
        where = cls.kind
        priors = check_shape(arrays, "priors", (None,), where)
        K = priors.shape[0]
        means = check_shape(arrays, "means", (K, None), where)
        d = means.shape[1]
        chol = check_shape(arrays, "chol", (K, d, d), where)
        A = check_shape(arrays, "A", (K, d, d), where)
        check_shape(arrays, "attractor", (d,), where)
        if K == 0 or not (np.all(priors > 0) and abs(priors.sum() - 1.0) < 1e-6):
            raise ArtifactError(f"{where}: array 'priors' = {priors.tolist()}, expected "
                                "positive values summing to 1", None, "priors")
        diag = np.diagonal(chol, axis1=1, axis2=2)
        if not (np.all(diag > 0) and np.allclose(chol, np.tril(chol))):
            raise ArtifactError(f"{where}: array 'chol' must hold lower-triangular factors "
                                "with a positive diagonal", None, "chol")
        high = np.linalg.eigvalsh(0.5 * (A + A.transpose(0, 2, 1))).max(axis=1)
        if not np.all(high < 0):
            k = int(np.argmax(high))
            raise ArtifactError(f"{where}: array 'A' is not stable: A[{k}] + A[{k}]^T has "
                                f"eigenvalue {2 * high[k]:.3g}, expected < 0", None, "A")
        margin = params.get("margin", "auto")
        if not isinstance(margin, str):
            margin = check_param(params, "margin", where)
        model = cls(n_components=K, margin=margin,
                    max_components=int(check_param(params, "max_components", where, 6)),
                    max_iter=int(check_param(params, "max_iter", where, 500)),
                    reg_covar=check_param(params, "reg_covar", where, 1e-3),
                    max_rate=check_param(params, "max_rate", where, 20.0),
                    n_init=int(check_param(params, "n_init", where, 1)))
        model.priors_ = np.array(arrays["priors"], dtype=float)
        model.means_ = np.array(arrays["means"], dtype=float)
        model.chol_ = np.array(arrays["chol"], dtype=float)
        model.covariances_ = model.chol_ @ model.chol_.transpose(0, 2, 1)
        model.A_ = np.array(arrays["A"], dtype=float)
        model.attractor_ = np.array(arrays["attractor"], dtype=float)
        model.n_features_in_ = d
        model.n_components_ = K
        model.margin_ = float(check_param(params, "margin_fitted", where, -float(high.max())))
        model.rate_cap_ = check_param(params, "rate_cap", where, np.inf)
        model.length_scale_ = check_param(params, "length_scale", where, 1.0)
        model.time_scale_ = check_param(params, "time_scale", where, 1.0)
        model.loss_ = params.get("loss")
        model.n_iter_ = params.get("n_iter")
        model.cv_errors_ = params.get("cv_errors")
        model._prepare()
        return model
