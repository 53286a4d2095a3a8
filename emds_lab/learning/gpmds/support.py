"""Support selection of GP-MDS: which demonstration points the GPs are conditioned on.

``"dense"``: every ``_DENSE_STRIDE``-th valid point (at most ``max_support``, default
``_DENSE_MAX``, evenly spaced), one Cholesky factorisation. ``"sparse"``: the greedy
selection of Kronander et al., points visited in demonstration order and added only where
the current model mispredicts them (speed or angle error above the thresholds); each
addition extends the Cholesky factor by one row.
"""

from __future__ import annotations

import cmath

import numpy as np

from emds_lab.ds import rodrigues

from ..gp import IncrementalGP
from ..targets import reshaping_targets

_DENSE_STRIDE = 2  # the dense support: every 2nd valid point ...
_DENSE_MAX = 1000  # ... at most this many, evenly spaced (one Cholesky: O(n^3 / 3))


def _unit_rows(A: np.ndarray) -> np.ndarray:
    """The rows of A (n, d) scaled to unit length (zero rows stay zero)."""
    return A / np.maximum(np.linalg.norm(A, axis=1, keepdims=True), 1e-300)


class SupportSelection:
    """Building the GPs on a dense or greedily selected support set (mixin of GPMDS)."""

    def _build(self, X, V, F, Y, valid, groups, hp, max_support=None, support=None) -> None:
        """The GP on the targets Y (n, n_out) with hyper-parameters hp: on every
        ``_DENSE_STRIDE``-th valid point (``support="dense"``) or on the points the greedy
        selection picks (``"sparse"``); ``support`` None: ``self.support``."""
        n_out = 2 if self.n_features_in_ == 2 else 4
        ls, sig, noise = hp  # the GP works on inputs in units of L (input_scale_)
        if max_support is None:
            max_support = self.max_support
        Xin = self._fit_inputs(X)
        if (self.support if support is None else support) == "dense":
            self.gp_ = IncrementalGP.from_points(
                *self._dense_points(Xin, Y, valid, max_support), ls / self.input_scale_, sig,
                noise)
            self.n_seen_, self.n_skipped_ = len(X), int(np.sum(~valid))
            return
        self.gp_ = IncrementalGP(ls / self.input_scale_, sig, noise, n_out, self.n_features_in_)
        self.n_seen_ = 0
        self.n_skipped_ = 0
        Fh, Vh = _unit_rows(F), _unit_rows(V)
        for g in dict.fromkeys(groups.tolist()):
            idx = np.flatnonzero(groups == g)
            self._select(Xin[idx], Y[idx], Fh[idx], Vh[idx], valid[idx], max_support, F[idx])

    @staticmethod
    def _dense_points(Xin, Y, valid, max_support=None) -> tuple[np.ndarray, np.ndarray]:
        """Every ``_DENSE_STRIDE``-th valid point in row order; ``max_support`` (default
        ``_DENSE_MAX``) of them, evenly spaced, if that is fewer."""
        idx = np.flatnonzero(valid)[::_DENSE_STRIDE]
        cap = _DENSE_MAX if max_support is None else int(max_support)
        if idx.size > cap:
            idx = idx[np.linspace(0, idx.size - 1, cap).round().astype(int)]
        return Xin[idx], Y[idx]

    def _select(self, Xin, Y, Fh, Vh, valid, max_support, F) -> None:
        self.n_seen_ += len(Xin)
        self.n_skipped_ += int(np.sum(~valid))
        for i in np.flatnonzero(valid):
            if max_support is not None and self.gp_.n_support >= int(max_support):
                break
            pred = self.gp_.predict_one(Xin[i])
            if self._mispredicted(pred, Y[i], Fh[i], Vh[i], F[i]):
                self.gp_.add(Xin[i], Y[i], update_alpha=False)
                self.gp_.update_alpha()

    def _add_demonstration(self, X: np.ndarray, V: np.ndarray) -> None:
        F = self.od(X)
        tg = reshaping_targets(F, V, None, self.min_speed_)
        Xin = self._fit_inputs(X)
        rot = tg.rotation
        valid = np.flatnonzero(tg.valid)
        if self.n_features_in_ == 2 and valid.size and not self._complex:
            # angle form: put the unwrapped angles on the model's branch (median difference)
            pred = self.gp_.predict(Xin[valid])[:, 0]
            rot = rot + 2.0 * np.pi * np.round(np.median(pred - rot[valid]) / (2.0 * np.pi))
        Y = np.round(self._targets(F, tg, rot, V), 9)  # as in fit
        Fh, Vh = _unit_rows(F), _unit_rows(V)
        self._select(Xin, Y, Fh, Vh, tg.valid, self.max_support, F)

    def _mispredicted(self, pred: np.ndarray, y: np.ndarray, f_hat: np.ndarray,
                      v_hat: np.ndarray, f: np.ndarray) -> bool:
        if self._velocity:  # the velocity the map gives at this point against v = s y
            w = self._velocity_from(pred[None, :], f[None, :])[0]
            v = self.velocity_scale_ * y[:3]
            if abs(np.linalg.norm(w) - np.linalg.norm(v)) / np.linalg.norm(v) \
                    > self.speed_threshold:
                return True
            cos = w @ v_hat / max(float(np.linalg.norm(w)), 1e-300)
            return float(np.arccos(np.clip(cos, -1.0, 1.0))) > self.angle_threshold
        if self._complex:  # compare speed factors and wrapped angles of 1 + p + i q
            zp, z = complex(1.0 + pred[0], pred[1]), complex(1.0 + y[0], y[1])
            k_pred = min(max(abs(zp) - 1.0, self.kappa_min), self.kappa_max)
            k = abs(z) - 1.0
            if abs(k_pred - k) / (1.0 + k) > self.speed_threshold:
                return True
            # angle of zp / z, in (-pi, pi]; zp = 0 (no direction) counts as mispredicted
            return zp == 0 or abs(cmath.phase(zp / z)) > self.angle_threshold
        k_pred = np.clip(pred[-1], self.kappa_min, self.kappa_max)
        if abs(k_pred - y[-1]) / (1.0 + y[-1]) > self.speed_threshold:
            return True
        if self.n_features_in_ == 2:
            return abs(pred[0] - y[0]) > self.angle_threshold
        d = rodrigues(pred[None, :3])[0] @ f_hat
        return float(np.arccos(np.clip(d @ v_hat, -1.0, 1.0))) > self.angle_threshold
