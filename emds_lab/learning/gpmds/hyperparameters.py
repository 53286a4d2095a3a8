"""Hyper-parameter selection of GP-MDS: marginal likelihood, then a validated grid.

The length scale, signal and noise std first maximise the GP marginal likelihood of the
targets. With validation, that choice and a grid round it are scored by the velocity
error on held-out demonstrations (leave-demonstrations-out, at most 3 folds; a learned OD
refitted on each fold's other demonstrations, so that it too is scored on demonstrations it
has not seen); only the candidates that beat the OD held out are kept, best first; their
held-out rollouts are then checked too (:mod:`.acceptance`).
"""

from __future__ import annotations

import logging
import warnings
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Iterator

import numpy as np
from sklearn.base import clone
from sklearn.exceptions import ConvergenceWarning

from .._od_base import LearnedOD, standardise
from ..metrics import relative_velocity_error
from ._params import is_auto

log = logging.getLogger(__package__)

_ML_POINTS = 200  # points (at most, evenly spaced) the marginal likelihood is maximised on
_GRID = (0.05, 0.1, 0.2, 0.3)  # validated length scales, in units of L
_NOISE_RATIOS = (0.3, 1.0, 3.0)  # validated noise stds, in units of the signal std
_VERIFY = 3  # support="sparse": best-scored candidates (at most) built sparse on the folds


@dataclass(frozen=True)
class Fold:
    """One fold of the held-out validation: the held-out rows (``test``, a mask), the OD
    the other demonstrations give, and its velocities, GP targets and valid points on them."""

    test: np.ndarray
    od: Any
    F: np.ndarray
    Y: np.ndarray
    valid: np.ndarray


def held_out_folds(groups: np.ndarray) -> list[np.ndarray]:
    """Row masks of the held-out demonstrations of each fold: the demonstrations in order,
    split into at most 3 contiguous folds."""
    ids = list(dict.fromkeys(groups.tolist()))
    return [np.isin(groups, [ids[i] for i in c])
            for c in np.array_split(np.arange(len(ids)), min(len(ids), 3))]


class HyperParameterSearch:
    """Marginal likelihood and held-out scoring of the hyper-parameters (mixin of GPMDS)."""

    @contextmanager
    def _using_od(self, od) -> Iterator[None]:
        """``self.od`` is ``od`` within the block."""
        kept, self.od = self.od, od
        try:
            yield
        finally:
            self.od = kept

    def _fold(self, X, V, F, Y, valid, groups, test) -> Fold:
        """The fold that holds out the rows ``test``. A learned OD (fitted on these
        demonstrations) is refitted on the others, so that it is scored on demonstrations
        it has not seen, like the candidates: the same estimator with its attractor and
        number of components kept, fitted as the OD was (its starts, its iterations and
        its choice among the starts), so that the candidates of the fold reshape an OD
        made as the OD is (an estimate of the OD's held-out error, not the OD used). A
        given OD (not learned) is used as it is."""
        train = ~test
        od = self.od
        if not isinstance(od, LearnedOD):
            return Fold(test, od, F[train], Y[train], valid[train])
        params = od.get_params()
        fixed = {"attractor_init": np.asarray(od.attractor, dtype=float),
                 "n_components": getattr(od, "n_components_", None)}
        od_fold = clone(od).set_params(**{k: v for k, v in fixed.items()
                                          if k in params and v is not None})
        od_fold.fit(X[train], V[train], groups[train])
        with self._using_od(od_fold):
            F_fold, tg, Y_fold = self._training_targets(X[train], V[train], groups[train])
        return Fold(test, od_fold, F_fold, Y_fold, tg.valid)

    def _marginal_likelihood(self, X, Y, valid, L) -> tuple[float, float, float]:
        """(length_scale, signal_std, noise_std): given ones, the rest by marginal likelihood
        (scikit-learn's optimiser within bounds; one at a bound is not warned about)."""
        given = [None if is_auto(v) else float(v)
                 for v in (self.length_scale, self.signal_std, self.noise_std)]
        if all(v is not None for v in given):
            return tuple(given)
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

        idx = np.flatnonzero(valid)
        if idx.size < 3:
            ls, sig, noise = 0.3 * L, 1.0, 0.1
        else:
            idx = idx[np.linspace(0, idx.size - 1, min(idx.size, _ML_POINTS)).astype(int)]
            U = standardise(self._inputs(X[idx]), L)
            ls0, sig0, noise0 = given
            kernel = (ConstantKernel(1.0 if sig0 is None else sig0**2,
                                     (1e-2, 1e2) if sig0 is None else "fixed")
                      * RBF(0.3 if ls0 is None else ls0 / L,
                            (0.02, 3.0) if ls0 is None else "fixed")
                      + WhiteKernel(1e-2 if noise0 is None else max(noise0**2, 1e-12),
                                    (1e-4, 1.0) if noise0 is None else "fixed"))
            with warnings.catch_warnings():
                # a value at a bound of this search is no failure: it is candidate 0 of the
                # held-out validation, which compares it with a grid (``validation_``)
                warnings.simplefilter("ignore", ConvergenceWarning)
                gpr = GaussianProcessRegressor(kernel, normalize_y=False).fit(U, Y[idx])
            k = gpr.kernel_
            ls = float(k.k1.k2.length_scale) * L
            sig, noise = float(np.sqrt(k.k1.k1.constant_value)), float(np.sqrt(k.k2.noise_level))
        out = tuple(g if g is not None else v for g, v in zip(given, (ls, sig, noise)))
        return out

    def _validated(self, hp, X, V, F, Y, valid, groups) -> list[tuple[int, tuple]]:
        """Candidates (index, hp) that beat the OD on held-out demonstrations, best first.

        The candidates are the marginal-likelihood choice and, for each hyper-parameter
        left "auto", a grid: length scales ``_GRID`` (units of L) times noise stds
        ``_NOISE_RATIOS`` (units of the signal std). Each candidate's dense GP is built on
        the other demonstrations (at most 3 folds) and scored by its velocity error on the
        held-out ones. With ``support="dense"`` that is the model used; with ``"sparse"`` the
        best-scored candidates (at most ``_VERIFY``) are then built by the greedy selection
        and scored again, in that order, until one beats the OD."""
        self._folds = [self._fold(X, V, F, Y, valid, groups, t) for t in held_out_folds(groups)]
        ls, sig, noise = hp
        L = self.data_length_scale_
        scales = [f * L for f in _GRID] if is_auto(self.length_scale) else [ls]
        noises = [r * sig for r in _NOISE_RATIOS] if is_auto(self.noise_std) else [noise]
        cands = [hp] + [(a, sig, b) for a in scales for b in noises if (a, sig, b) != hp]
        od_err = float(np.mean([relative_velocity_error(f.od, X[f.test], V[f.test])
                                for f in self._folds]))

        def held_out(c, support) -> float:
            errs = []
            for f in self._folds:
                with self._using_od(f.od):
                    self._build(X[~f.test], V[~f.test], f.F, f.Y, f.valid, groups[~f.test], c,
                                support=support)
                    errs.append(relative_velocity_error(self.predict, X[f.test], V[f.test]))
            return float(np.mean(errs))

        dense = [held_out(c, "dense") for c in cands]
        order = sorted(range(len(cands)), key=dense.__getitem__)
        if self.support == "dense":
            results = {i: dense[i] for i in order}
        else:
            results = {}
            for i in order[:_VERIFY]:
                results[i] = held_out(cands[i], "sparse")
                if results[i] < od_err:
                    break  # only the first candidate that beats the OD goes to the guards
        self.validation_ = {
            "od_velocity_error": od_err,
            "od_refitted": any(f.od is not self.od for f in self._folds),
            "candidates": [{"length_scale": c[0], "signal_std": c[1], "noise_std": c[2],
                            "dense_velocity_error": e, "velocity_error": results.get(i)}
                           for i, (c, e) in enumerate(zip(cands, dense))],
            "chosen": "od",
            "rejected": [f"candidate {i}: held-out velocity error {results[i]:.4g} >= the "
                         f"OD's {od_err:.4g}" for i in results if not results[i] < od_err],
        }
        log.info("GP-MDS validation: OD held-out error %.4g, dense %s, %s %s", od_err,
                 [round(e, 4) for e in dense], self.support,
                 {i: round(e, 4) for i, e in results.items()})
        return [(i, cands[i]) for i in sorted(results, key=results.__getitem__)
                if results[i] < od_err]
