"""A small Gaussian process regressor that grows one point at a time.

Squared-exponential kernel ``k(a, b) = signal_std^2 exp(-|a - b|^2 / (2 length_scale^2))``
plus ``noise_std^2`` on the diagonal, zero prior mean, fixed hyper-parameters. Several
outputs share the inputs and the kernel (so one Cholesky factor serves them all); each
output is still an independent GP. Points are added with a rank-one extension of the
Cholesky factor, O(n^2) per point instead of O(n^3) for a refit.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.linalg import solve_triangular

from ._gp_kernel import posterior_mean
from .artifacts import ArtifactError, check_param, check_shape

__all__ = ["IncrementalGP"]

_CHUNK = 4096  # rows of the cross-kernel evaluated at once in predict (memory bound)


class IncrementalGP:
    """Multi-output GP with incremental Cholesky updates.

    Parameters
    ----------
    length_scale, signal_std, noise_std : float
    n_outputs : int
    input_dim : int

    Attributes
    ----------
    X_ : array, shape (n, input_dim)
        Support points.
    Y_ : array, shape (n, n_outputs)
    L_ : array, shape (n, n)
        Lower Cholesky factor of ``K + noise_std^2 I``.
    alpha_ : array, shape (n, n_outputs)
        ``(K + noise_std^2 I)^-1 Y``.
    """

    def __init__(self, length_scale: float, signal_std: float, noise_std: float,
                 n_outputs: int, input_dim: int) -> None:
        for name, v in (("length_scale", length_scale), ("signal_std", signal_std)):
            if not v > 0:
                raise ValueError(f"{name} must be positive, got {v}")
        if not noise_std >= 0:
            raise ValueError(f"noise_std must be >= 0, got {noise_std}")
        self.length_scale = float(length_scale)
        self.signal_std = float(signal_std)
        self.noise_std = float(noise_std)
        self.n_outputs = int(n_outputs)
        self.input_dim = int(input_dim)
        self._n = 0
        self._X = np.empty((16, self.input_dim))
        self._Y = np.empty((16, self.n_outputs))
        self._L = np.zeros((16, 16))
        self._w = np.empty((16, self.n_outputs))  # L^-1 Y
        self.alpha_ = np.empty((0, self.n_outputs))

    # -- views on the growing buffers -------------------------------------------------
    @property
    def n_support(self) -> int:
        return self._n

    @property
    def X_(self) -> np.ndarray:
        return self._X[: self._n]

    @property
    def Y_(self) -> np.ndarray:
        return self._Y[: self._n]

    @property
    def L_(self) -> np.ndarray:
        return self._L[: self._n, : self._n]

    def kernel(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """Cross-covariance, shape (len(A), len(B)), without the noise term."""
        Bs = np.asarray(B, dtype=float) / self.length_scale
        E = self._unit_kernel(A, Bs, -0.5 * np.sum(Bs * Bs, axis=1))
        E *= self.signal_std**2
        return E

    def _unit_kernel(self, A: np.ndarray, Bs: np.ndarray, b_half: np.ndarray) -> np.ndarray:
        """``exp(-|a - b|^2 / (2 length_scale^2))``, shape (len(A), len(Bs)), from the
        scaled ``Bs = B / length_scale`` and ``b_half = -|Bs|^2 / 2``: one product and
        in-place updates of one array, instead of a new array per step; the exponential
        is most of what is left."""
        As = np.asarray(A, dtype=float) / self.length_scale
        E = As @ Bs.T
        E += (-0.5 * np.sum(As * As, axis=1))[:, None]
        E += b_half[None, :]
        np.minimum(E, 0.0, out=E)
        return np.exp(E, out=E)

    def _scaled_support(self) -> tuple[np.ndarray, np.ndarray]:
        """``(X_ / length_scale, -|X_ / length_scale|^2 / 2)``, cached until the support
        set or the length scale changes (predict calls this once per batch)."""
        cache = getattr(self, "_support_cache", None)
        if (cache is None or cache[0] is not self._X or cache[1] != self._n
                or cache[2] != self.length_scale):
            Bs = self.X_ / self.length_scale
            cache = (self._X, self._n, self.length_scale, Bs, -0.5 * np.sum(Bs * Bs, axis=1))
            self._support_cache = cache
        return cache[3], cache[4]

    def _grow(self) -> None:
        cap = 2 * self._X.shape[0]
        for name, shape in (("_X", (cap, self.input_dim)), ("_Y", (cap, self.n_outputs)),
                            ("_w", (cap, self.n_outputs))):
            new = np.empty(shape)
            new[: self._n] = getattr(self, name)[: self._n]
            setattr(self, name, new)
        L = np.zeros((cap, cap))
        L[: self._n, : self._n] = self.L_
        self._L = L

    def add(self, x: np.ndarray, y: np.ndarray, update_alpha: bool = True) -> bool:
        """Add one point (rank-one Cholesky extension).

        Returns False (and adds nothing) when the point is numerically already in the
        span of the support set (pivot below 1e-12 of the prior variance).
        """
        x = np.asarray(x, dtype=float).reshape(self.input_dim)
        y = np.asarray(y, dtype=float).reshape(self.n_outputs)
        n = self._n
        kxx = self.signal_std**2 + self.noise_std**2
        if n:
            k = self.kernel(self.X_, x[None, :])[:, 0]
            l = solve_triangular(self.L_, k, lower=True, check_finite=False)
            pivot2 = kxx - l @ l
        else:
            l = np.empty(0)
            pivot2 = kxx
        if pivot2 <= 1e-12 * kxx:
            return False
        if n == self._X.shape[0]:
            self._grow()
        pivot = np.sqrt(pivot2)
        self._X[n], self._Y[n] = x, y
        self._L[n, :n] = l
        self._L[n, n] = pivot
        self._w[n] = (y - l @ self._w[:n]) / pivot
        self._n = n + 1
        if update_alpha:
            self.update_alpha()
        return True

    def update_alpha(self) -> None:
        """Recompute ``alpha_ = L^-T (L^-1 Y)`` (O(n^2))."""
        n = self._n
        self.alpha_ = (solve_triangular(self.L_, self._w[:n], lower=True, trans="T",
                                        check_finite=False) if n else
                       np.empty((0, self.n_outputs)))

    def scale_targets(self, factor: float) -> None:
        """Multiply the targets by ``factor`` in place: the posterior mean becomes
        ``factor`` times what it was (it is linear in Y), the variance is unchanged (it
        does not depend on Y). Exact and O(n): ``Y``, ``L^-1 Y`` and ``alpha_`` scale."""
        n = self._n
        self._Y[:n] *= factor
        self._w[:n] *= factor
        self.alpha_ = self.alpha_ * factor

    def predict_one(self, x: np.ndarray) -> np.ndarray:
        """Posterior mean at one point x (input_dim,), shape (n_outputs,): :meth:`predict`
        without its batching overhead (the greedy support selection calls this per point)."""
        if self._n == 0:
            return np.zeros(self.n_outputs)
        D = self.X_ - x
        k = np.exp((-0.5 / self.length_scale**2) * np.einsum("ij,ij->i", D, D))
        return (self.signal_std**2 * k) @ self.alpha_

    def predict_mean(self, X: np.ndarray) -> np.ndarray:
        """Posterior mean (n, n_outputs), by the compiled loop of
        :func:`._gp_kernel.posterior_mean`: each term's exponent from ``x / l - b``
        directly, and the terms of support points more than sqrt(80) length scales away
        (kernel below 4.2e-18 of the signal variance) skipped. Within 1e-13 of the terms'
        magnitudes of the direct sum, and 1e-10 of ``predict`` (which expands the
        squared distance; ``tests/learning/test_gp_mean.py``); faster on GP-MDS's batches
        (about 100 points, 400 support points), the more so the shorter the length
        scale. A point with a NaN or inf coordinate gets NaN, as from ``predict``. GP-MDS
        calls this; ``predict`` stays numpy's, so the h_s activations of the shipped
        experiments keep their bits."""
        X = np.ascontiguousarray(X, dtype=float)
        if self._n == 0:
            return np.zeros((X.shape[0], self.n_outputs))
        Bs, _ = self._scaled_support()
        mean = posterior_mean(X, Bs, np.ascontiguousarray(self.alpha_), self.length_scale,
                              self.signal_std**2)
        bad = ~np.isfinite(X).all(axis=1)  # the loop would skip their terms: 0, not NaN
        if bad.any():
            mean[bad] = np.nan
        return mean

    def predict(self, X: np.ndarray, return_std: bool = False):
        """Posterior mean (n, n_outputs) (and latent std (n,), shared by the outputs)."""
        X = np.asarray(X, dtype=float)
        mean = np.zeros((X.shape[0], self.n_outputs))
        std = np.full(X.shape[0], self.signal_std) if return_std else None
        if self._n == 0:
            return (mean, std) if return_std else mean
        Bs, b_half = self._scaled_support()
        for start in range(0, X.shape[0], _CHUNK):
            sl = slice(start, start + _CHUNK)
            E = self._unit_kernel(X[sl], Bs, b_half)  # the kernel / signal_std^2
            mean[sl] = (E @ self.alpha_) * self.signal_std**2
            if return_std:
                Ks = E * self.signal_std**2
                V = solve_triangular(self.L_, Ks.T, lower=True, check_finite=False)
                var = self.signal_std**2 - np.sum(V * V, axis=0)
                std[sl] = np.sqrt(np.maximum(var, 0.0))
        return (mean, std) if return_std else mean

    @classmethod
    def from_points(cls, X: np.ndarray, Y: np.ndarray, length_scale: float, signal_std: float,
                    noise_std: float) -> "IncrementalGP":
        """The GP on all of X (n, input_dim), Y (n, n_outputs) at once: one Cholesky
        factorisation, O(n^3 / 3), instead of n rank-one extensions. Same model as adding the
        points one by one, when none is in the span of the others (noise_std > 0)."""
        X = np.asarray(X, dtype=float)
        Y = np.asarray(Y, dtype=float)
        gp = cls(length_scale, signal_std, noise_std, Y.shape[1], X.shape[1])
        n = len(X)
        if not n:
            return gp
        K = gp.kernel(X, X)
        K[np.diag_indices(n)] += noise_std**2
        try:
            Lf = np.linalg.cholesky(K)
        except np.linalg.LinAlgError:  # (near-)duplicate points without noise: one by one
            for x, y in zip(X, Y):
                gp.add(x, y, update_alpha=False)
            gp.update_alpha()
            return gp
        cap = max(16, n)
        gp._X, gp._Y = np.empty((cap, gp.input_dim)), np.empty((cap, gp.n_outputs))
        gp._w, gp._L = np.empty((cap, gp.n_outputs)), np.zeros((cap, cap))
        gp._X[:n], gp._Y[:n], gp._L[:n, :n] = X, Y, Lf
        gp._w[:n] = solve_triangular(Lf, Y, lower=True, check_finite=False)
        gp._n = n
        gp.update_alpha()
        return gp

    def get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """Hyper-parameters and arrays (support set, factor, weights) for an artifact."""
        params = {"length_scale": self.length_scale, "signal_std": self.signal_std,
                  "noise_std": self.noise_std, "n_outputs": self.n_outputs,
                  "input_dim": self.input_dim}
        arrays = {"X": self.X_.copy(), "Y": self.Y_.copy(), "L": self.L_.copy(),
                  "w": self._w[: self._n].copy(), "alpha": self.alpha_.copy()}
        return params, arrays

    @classmethod
    def from_state(cls, params: dict[str, Any], arrays: dict[str, np.ndarray],
                   where: str = "gp") -> "IncrementalGP":
        """Rebuild exactly (the stored factor and weights are used, not recomputed), after
        checking the hyper-parameters (positive) and the arrays (finite, consistent shapes,
        a lower-triangular factor with a positive diagonal)."""
        for name in ("length_scale", "signal_std"):
            check_param(params, name, where)
        check_param(params, "noise_std", where, positive=False)
        if not params["noise_std"] >= 0:
            raise ArtifactError(f"{where}: param 'noise_std' is {params['noise_std']}, "
                                "expected >= 0", None, "noise_std")
        n_out = int(check_param(params, "n_outputs", where))
        d = int(check_param(params, "input_dim", where))
        Xs = check_shape(arrays, "X", (None, d), where)
        n = Xs.shape[0]
        check_shape(arrays, "Y", (n, n_out), where)
        Lf = check_shape(arrays, "L", (n, n), where)
        check_shape(arrays, "w", (n, n_out), where)
        check_shape(arrays, "alpha", (n, n_out), where)
        if n and not (np.all(np.diag(Lf) > 0) and np.allclose(Lf, np.tril(Lf))):
            raise ArtifactError(f"{where}: array 'L' must be lower triangular with a positive "
                                "diagonal", None, "L")
        gp = cls(params["length_scale"], params["signal_std"], params["noise_std"],
                 n_out, d)
        n = arrays["X"].shape[0]
        cap = max(16, n)
        gp._X = np.empty((cap, gp.input_dim))
        gp._Y = np.empty((cap, gp.n_outputs))
        gp._w = np.empty((cap, gp.n_outputs))
        gp._L = np.zeros((cap, cap))
        gp._X[:n], gp._Y[:n], gp._w[:n] = arrays["X"], arrays["Y"], arrays["w"]
        gp._L[:n, :n] = arrays["L"]
        gp._n = n
        gp.alpha_ = np.array(arrays["alpha"], dtype=float)
        return gp
