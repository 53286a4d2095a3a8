"""The zeros of ``1 + p + i q`` of a 2-D GP-MDS map, and the cut that removes them.

In the 2-D complex form the map is ``M = I + [[p, -q], [q, p]]``, i.e. the complex number
``1 + p + i q``. Where it vanishes the rotation is undefined and the field's direction
turns once round the point: such a zero can trap starts or let them circle it. The zeros
are joined, to each other or to the identity ball, by segments of the curve ``q = 0``
along which ``p < -1``. The cut scales the map down near those segments only,
``M = I + a(x) (M_GP - I)`` with ``a = a0`` on them (rising to 1 within about
``cut_width`` length scales); as ``a0 p > -1`` there, ``1 + a (p + i q)`` has no zero.
Everything is found on a ``_ZERO_GRID``-square grid over the data's box, doubled.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

_ZERO_GRID = 120  # grid points per axis of the search for zeros of 1 + p + i q
_ZERO_MAX = 50  # zeros whose surroundings the rollout guard starts from
_CUT_LOWERINGS = 4  # halvings of a cut's floor while the grid still sees a zero
# query points x cut points up to which the cut's distances are computed directly rather
# than by the KD-tree (faster for small batches; the same distances to the last bit)
_CUT_DIRECT = 1000


class ZeroCut:
    """Zeros of ``1 + p + i q`` on the grid and the cut near them (mixin of GPMDS)."""

    def _grid_outputs(self, X: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """``(axes, outputs)``: the GP outputs (p, q), shape (G, G, 2), on the
        ``_ZERO_GRID``-square grid over the data's box, doubled (2-D). Kept for the GP
        they came from (the rescues ask for them several times); :meth:`_shrink` scales
        them with the targets."""
        memo = getattr(self, "_grid", None)
        if memo is not None and memo[0] is self.gp_ and memo[1] is self.gp_.alpha_ \
                and memo[2] is X and memo[5] is self.cut_points_:
            return memo[3], memo[4]
        lo, hi = X.min(axis=0), X.max(axis=0)
        axes = [np.linspace(c - h, c + h, _ZERO_GRID) for c, h in zip(0.5 * (lo + hi), hi - lo)]
        G = np.stack(np.meshgrid(*axes), axis=-1).reshape(-1, 2)
        Y = self._outputs(self._inputs(G)).reshape(_ZERO_GRID, _ZERO_GRID, 2)
        self._grid = (self.gp_, self.gp_.alpha_, X, axes, Y, self.cut_points_)
        return axes, Y

    def _shrink(self, factor: float) -> None:
        """Targets (so the GP mean, M - I) times ``factor``, the grid outputs with them."""
        memo = getattr(self, "_grid", None)
        fresh = memo is not None and memo[0] is self.gp_ and memo[1] is self.gp_.alpha_
        self.gp_.scale_targets(factor)
        if fresh:
            self._grid = (self.gp_, self.gp_.alpha_, memo[2], memo[3], memo[4] * factor,
                          memo[5])

    def _zero_free_scale(self, X: np.ndarray) -> float:
        """Complex form: the largest a <= 1 for which ``1 + a (p + i q)`` has no zero on
        the grid of :meth:`_zero_starts` outside the identity ball: ``1 / max(-p)`` where
        q changes sign between neighbouring grid points (p interpolated there) and p < -1.
        1.0 when there is no such point (or not the complex form)."""
        if not self._complex:
            return 1.0
        _, p = self._crossings(X)
        return 1.0 / max(1.0, float(np.max(-p))) if p.size else 1.0

    def _crossings(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(points, p)``: where q changes sign between neighbouring points of the grid of
        :meth:`_grid_outputs` with p < -1 there (p and the position interpolated), outside
        the identity ball; points in world coordinates, shape (m, 2). The segments of
        ``q = 0, p < -1`` these sample join the zeros of ``1 + p + i q`` (where p = -1)
        to each other or to the identity ball."""
        axes, Y = self._grid_outputs(X)
        x_star = np.asarray(self.od.attractor, dtype=float)
        points, values = [], []
        # neighbours along a row (x varies), then along a column (y varies)
        for a, b, along_x in ((Y[:, :-1], Y[:, 1:], True), (Y[:-1], Y[1:], False)):
            cross = np.sign(a[..., 1]) != np.sign(b[..., 1])
            row, col = np.nonzero(cross)
            (p0, q0), (p1, q1) = a[cross].T, b[cross].T
            t = q0 / (q0 - q1)
            if along_x:
                xy = np.column_stack([axes[0][col] + t * (axes[0][col + 1] - axes[0][col]),
                                      axes[1][row]])
            else:
                xy = np.column_stack([axes[0][col],
                                      axes[1][row] + t * (axes[1][row + 1] - axes[1][row])])
            p = p0 + t * (p1 - p0)
            keep = (p < -1.0) & (np.linalg.norm(xy - x_star, axis=1) > self.identity_radius_)
            points.append(xy[keep])
            values.append(p[keep])
        return np.vstack(points), np.concatenate(values)

    def _cut(self, X: np.ndarray, floor: float) -> float:
        """Scale the map down to ``floor`` near :meth:`_crossings` (``cut_width`` length
        scales wide) and return the floor used: ``1 + a (p + i q)`` can vanish only where
        q = 0 and a p = -1, and on those points a = ``floor``, 0.9 / max(-p) over them.
        While the grid still sees a zero, the floor is halved (at most ``_CUT_LOWERINGS``
        times; a zero left then is the guard's to judge)."""
        points, _ = self._crossings(X)
        self._set_cut(self._inputs(points), floor, float(self.cut_width) * self.length_scale_)
        for _ in range(_CUT_LOWERINGS):
            if not self._zero_starts(X).size:
                break
            # a zero between the grid's crossings, where a has risen above the floor
            floor *= 0.5
            self._set_cut(self.cut_points_, floor, self.cut_sigma_)
        return floor

    def _set_cut(self, points: np.ndarray, floor: float, sigma: float) -> None:
        self.cut_points_ = np.asarray(points, dtype=float).reshape(-1, self.n_features_in_)
        self.cut_floor_, self.cut_sigma_ = float(floor), float(sigma)
        self._cut_tree = cKDTree(self.cut_points_) if len(self.cut_points_) else None
        self._grid = None

    def _cut_factor(self, Xin: np.ndarray) -> np.ndarray | None:
        """a(x) of the cut (see ``cut_width``) at map inputs Xin (n, 2); None: no cut."""
        tree = getattr(self, "_cut_tree", None)
        if tree is None:
            return None
        Xin = np.asarray(Xin, dtype=float)
        if len(Xin) * len(self.cut_points_) <= _CUT_DIRECT:
            d = self._cut_distances(Xin)
        else:
            try:
                d = tree.query(Xin)[0]
            except ValueError:  # it refuses NaN and inf rows: those directly (NaN; inf: 1)
                finite = np.all(np.isfinite(Xin), axis=1)
                d = np.empty(len(Xin))
                d[~finite] = self._cut_distances(Xin[~finite])
                d[finite] = tree.query(Xin[finite])[0]
        return 1.0 - (1.0 - self.cut_floor_) * np.exp(-0.5 * (d / self.cut_sigma_) ** 2)

    def _cut_distances(self, Xin: np.ndarray) -> np.ndarray:
        """Distances from each row of Xin to the nearest cut point, computed directly (the
        KD-tree's bits for finite rows)."""
        D = Xin[:, None, :] - self.cut_points_[None, :, :]
        return np.sqrt(np.min(np.sum(D * D, axis=-1), axis=1))

    def _zero_starts(self, X: np.ndarray) -> np.ndarray:
        """Complex form: rollout starts round the zeros of ``1 + p + i q`` of index +1
        outside the identity ball, shape (8 k, 2) (k <= ``_ZERO_MAX``, nearest the data's
        centre first); other forms: none.

        The zeros are the cells of a ``_ZERO_GRID``-square grid over the data's box,
        doubled, round which the argument of ``1 + p + i q`` turns by +2 pi. At such a zero
        the rotation is undefined (kappa is clamped to kappa_min), the field's direction
        turns once round it and can make it a sink whose basin random starts can miss
        (``tests/learning/test_lasa.py``, the Snake). A zero of index -1 is a saddle of the
        directions and traps nothing. Eight starts on a circle of one cell round each put
        the guard's rollouts where such a basin would be."""
        if not self._complex:
            return np.empty((0, X.shape[1]))
        lo, hi = X.min(axis=0), X.max(axis=0)
        axes, Y = self._grid_outputs(X)
        a = np.arctan2(Y[..., 1], 1.0 + Y[..., 0])

        def turn(u, v):
            return np.angle(np.exp(1j * (v - u)))

        winding = (turn(a[:-1, :-1], a[:-1, 1:]) + turn(a[:-1, 1:], a[1:, 1:])
                   + turn(a[1:, 1:], a[1:, :-1]) + turn(a[1:, :-1], a[:-1, :-1]))
        cells = np.argwhere(winding > np.pi)
        if not cells.size:
            return np.empty((0, 2))
        centres = np.column_stack([0.5 * (axes[0][cells[:, 1]] + axes[0][cells[:, 1] + 1]),
                                   0.5 * (axes[1][cells[:, 0]] + axes[1][cells[:, 0] + 1])])
        x_star = np.asarray(self.od.attractor, dtype=float)
        centres = centres[np.linalg.norm(centres - x_star, axis=1) > self.identity_radius_]
        centres = centres[np.argsort(np.linalg.norm(centres - 0.5 * (lo + hi), axis=1))]
        cell = np.array([ax[1] - ax[0] for ax in axes])
        angles = np.linspace(0.0, 2.0 * np.pi, 8, endpoint=False)
        ring = np.column_stack([np.cos(angles), np.sin(angles)]) * cell
        return (centres[:_ZERO_MAX, None, :] + ring[None, :, :]).reshape(-1, 2)
