"""Activation models h_s(s) in [0, 1]: how much the external signal lets the modulation act.

Every model takes one signal value, shape (m,) (or a scalar when m = 1), and returns a
float, or a batch (n, m) and returns (n,). Outputs always lie in [0, 1].
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from .locality import smoothstep


@runtime_checkable
class Activation(Protocol):
    input_dim: int

    def __call__(self, s: np.ndarray | float) -> np.ndarray | float: ...


def _signal_batch(s: np.ndarray | float, input_dim: int) -> tuple[np.ndarray, bool]:
    S = np.asarray(s, dtype=float)
    single = S.ndim <= 1 and (S.ndim == 0 or S.shape[0] == input_dim)
    if S.ndim == 0:
        S = S.reshape(1, 1)
    elif S.ndim == 1:
        S = S[None, :] if single else S[:, None]
    if S.ndim != 2 or S.shape[1] != input_dim:
        raise ValueError(
            f"signal must have shape ({input_dim},) or (n, {input_dim}), got {np.shape(s)}"
        )
    return S, single


def _finish(h: np.ndarray, single: bool) -> np.ndarray | float:
    h = np.minimum(np.maximum(h, 0.0), 1.0)  # np.clip, at a third of its call cost
    return float(h[0]) if single else h


def _check_unit(name: str, value: float) -> float:
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{name} must lie in [0, 1], got {value}")
    return float(value)


class ConstantActivation:
    """h_s(s) = value for every s: 1 gives LMDS, 0 the original dynamics."""

    def __init__(self, value: float = 1.0, input_dim: int = 1) -> None:
        self.value = _check_unit("value", value)
        self.input_dim = int(input_dim)

    def __call__(self, s: np.ndarray | float) -> np.ndarray | float:
        S, single = _signal_batch(s, self.input_dim)
        return _finish(np.full(S.shape[0], self.value), single)


class SmoothStepActivation:
    """C1 smoothstep from ``h0`` at ``s <= s0`` to ``h1`` at ``s >= s1`` (on ``s[index]``).

    Either direction: ``h0=1, h1=0`` falls with s (the paper's Fig. 1), ``h0=0, h1=1`` rises.
    """

    def __init__(
        self, s0: float, s1: float, h0: float = 1.0, h1: float = 0.0, index: int = 0,
        input_dim: int = 1,
    ) -> None:
        if not s1 > s0:
            raise ValueError(f"need s0 < s1, got s0={s0}, s1={s1}")
        self.s0, self.s1 = float(s0), float(s1)
        self.h0, self.h1 = _check_unit("h0", h0), _check_unit("h1", h1)
        self.index, self.input_dim = int(index), int(input_dim)

    def __call__(self, s: np.ndarray | float) -> np.ndarray | float:
        if isinstance(s, float) and self.input_dim == 1:  # one value: the same in floats
            t = min(max((s - self.s0) / (self.s1 - self.s0), 0.0), 1.0)
            h = self.h0 + (self.h1 - self.h0) * (t * t * (3.0 - 2.0 * t))
            return min(max(h, 0.0), 1.0)
        S, single = _signal_batch(s, self.input_dim)
        t = smoothstep((S[:, self.index] - self.s0) / (self.s1 - self.s0))
        return _finish(self.h0 + (self.h1 - self.h0) * t, single)


class LogisticActivation:
    """Logistic from ``h0`` (s well below s0) to ``h1`` (s well above s1).

    Centred at (s0 + s1) / 2 and scaled so that 1 % and 99 % of the transition are reached
    at s0 and s1.
    """

    def __init__(
        self, s0: float, s1: float, h0: float = 1.0, h1: float = 0.0, index: int = 0,
        input_dim: int = 1,
    ) -> None:
        if not s1 > s0:
            raise ValueError(f"need s0 < s1, got s0={s0}, s1={s1}")
        self.s0, self.s1 = float(s0), float(s1)
        self.h0, self.h1 = _check_unit("h0", h0), _check_unit("h1", h1)
        self.index, self.input_dim = int(index), int(input_dim)
        self._center = 0.5 * (self.s0 + self.s1)
        self._width = (self.s1 - self.s0) / (2.0 * np.log(99.0))

    def __call__(self, s: np.ndarray | float) -> np.ndarray | float:
        S, single = _signal_batch(s, self.input_dim)
        z = (S[:, self.index] - self._center) / self._width
        t = 0.5 * (1.0 + np.tanh(0.5 * z))  # logistic, overflow-free
        return _finish(self.h0 + (self.h1 - self.h0) * t, single)


class TableActivation:
    """Piecewise-linear interpolation of a table (s_i, h_i); constant beyond its ends."""

    def __init__(self, s: list[float], h: list[float], index: int = 0, input_dim: int = 1) -> None:
        self.s = np.asarray(s, dtype=float).reshape(-1)
        self.h = np.asarray(h, dtype=float).reshape(-1)
        if self.s.size < 2 or self.s.size != self.h.size:
            raise ValueError(
                f"table needs >= 2 points and as many s as h values, got {self.s.size} s "
                f"and {self.h.size} h"
            )
        if np.any(np.diff(self.s) <= 0):
            raise ValueError(f"table s values must be strictly increasing, got {self.s.tolist()}")
        if np.any(self.h < 0) or np.any(self.h > 1):
            raise ValueError(f"table h values must lie in [0, 1], got {self.h.tolist()}")
        self.index, self.input_dim = int(index), int(input_dim)

    def __call__(self, s: np.ndarray | float) -> np.ndarray | float:
        S, single = _signal_batch(s, self.input_dim)
        return _finish(np.interp(S[:, self.index], self.s, self.h), single)


class GPActivation:
    """h_s(s) by Gaussian process regression on (s, h) samples, clipped to [0, 1].

    Kernel: ``signal_std^2 * RBF(length_scale) + WhiteKernel(noise_std^2)`` (squared
    exponential plus noise), as in the paper. With ``optimize=False`` the hyper-parameters
    are used as given (the paper set them by hand); with ``optimize=True`` they are fitted by
    maximum marginal likelihood starting from the given values. Far from the data the GP
    falls back to ``prior_mean`` (the paper's GP fell back to 0).

    Parameters
    ----------
    length_scale : float or list of float
        One per signal dimension, or one shared.
    signal_std, noise_std : float
    prior_mean : float
    optimize : bool
    """

    def __init__(
        self,
        length_scale: float | list[float] = 0.1,
        signal_std: float = 1.0,
        noise_std: float = 0.05,
        prior_mean: float = 0.0,
        optimize: bool = False,
    ) -> None:
        self.length_scale = length_scale
        self.signal_std = signal_std
        self.noise_std = noise_std
        self.prior_mean = prior_mean
        self.optimize = optimize

    def _kernel(self) -> Any:
        # scikit-learn is imported here, not at module level: it costs ~1 s at start-up
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

        ls = np.atleast_1d(np.asarray(self.length_scale, dtype=float))
        ls = float(ls[0]) if ls.size == 1 else ls
        # exact variances when rebuilt from a saved state (std -> variance is not bit-exact)
        signal_var, noise_var = getattr(self, "_variances", (self.signal_std**2, self.noise_std**2))
        fixed = not self.optimize
        return ConstantKernel(signal_var, "fixed" if fixed else (1e-4, 1e4)) * RBF(
            ls, "fixed" if fixed else (1e-5, 1e5)
        ) + WhiteKernel(noise_var, "fixed" if fixed else (1e-10, 1e2))

    def fit(self, S: np.ndarray, H: np.ndarray) -> GPActivation:
        """Fit on samples.

        Parameters
        ----------
        S : array, shape (n, m) or (n,)
            Signal values.
        H : array, shape (n,)
            Activation values in [0, 1].
        """
        S = np.asarray(S, dtype=float)
        S = S[:, None] if S.ndim == 1 else S
        H = np.asarray(H, dtype=float).reshape(-1)
        if S.ndim != 2 or S.shape[0] != H.shape[0] or S.shape[0] == 0:
            raise ValueError(f"need S (n, m) and H (n,) with n > 0, got {S.shape} and {H.shape}")
        if not (np.all(np.isfinite(S)) and np.all(np.isfinite(H))):
            raise ValueError("S and H must be finite")
        if np.any(H < 0) or np.any(H > 1):
            raise ValueError(f"H must lie in [0, 1], got min {H.min()}, max {H.max()}")
        from sklearn.gaussian_process import GaussianProcessRegressor

        self.input_dim = S.shape[1]
        self.gp_ = GaussianProcessRegressor(
            kernel=self._kernel(), optimizer="fmin_l_bfgs_b" if self.optimize else None,
            normalize_y=False,
        )
        self.gp_.fit(S, H - self.prior_mean)
        self.S_train_, self.H_train_ = S, H
        return self

    def predict(self, S: np.ndarray, return_std: bool = False):
        """Unclipped GP mean (n,) (and std (n,)) for plotting; use ``__call__`` for h."""
        S = np.asarray(S, dtype=float)
        S = S[:, None] if S.ndim == 1 else S
        if return_std:
            mean, std = self.gp_.predict(S, return_std=True)
            return mean + self.prior_mean, std
        return self.gp_.predict(S) + self.prior_mean

    def __call__(self, s: np.ndarray | float) -> np.ndarray | float:
        if not hasattr(self, "gp_"):
            raise RuntimeError("GPActivation is not fitted: call fit(S, H) or load an artifact")
        S, single = _signal_batch(s, self.input_dim)
        return _finish(self.gp_.predict(S) + self.prior_mean, single)

    def fitted_hyperparameters(self) -> dict[str, Any]:
        """Kernel hyper-parameters after fitting (equal to the given ones when not optimised)."""
        k = self.gp_.kernel_
        ls = np.atleast_1d(k.k1.k2.length_scale).astype(float).tolist()
        return {
            "length_scale": ls if len(ls) > 1 else ls[0],
            "signal_std": float(np.sqrt(k.k1.k1.constant_value)),
            "noise_std": float(np.sqrt(k.k2.noise_level)),
        }

    def get_params_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """JSON-able parameters and arrays that rebuild this fitted model exactly."""
        k = self.gp_.kernel_
        params = {"prior_mean": float(self.prior_mean), "optimize": bool(self.optimize),
                  "signal_variance": float(k.k1.k1.constant_value),
                  "noise_variance": float(k.k2.noise_level)}
        params.update(self.fitted_hyperparameters())
        return params, {"S": self.S_train_, "H": self.H_train_}

    @classmethod
    def from_params_state(
        cls, params: dict[str, Any], arrays: dict[str, np.ndarray]
    ) -> GPActivation:
        """Rebuild: the stored (fitted) hyper-parameters, fixed, refit on the stored samples."""
        model = cls(
            length_scale=params["length_scale"], signal_std=params["signal_std"],
            noise_std=params["noise_std"], prior_mean=params.get("prior_mean", 0.0),
            optimize=False,
        )
        if "signal_variance" in params and "noise_variance" in params:
            model._variances = (float(params["signal_variance"]), float(params["noise_variance"]))
        model.fit(arrays["S"], arrays["H"])
        model.optimize = bool(params.get("optimize", False))
        return model
