"""``emds-lab-bench gp``: the GP's ``predict`` against the formula it replaced, in one process.

:meth:`emds_lab.learning.gp.IncrementalGP.predict` evaluates the kernel from support points
scaled once and cached, with one product and in-place updates of one array. The formula it
replaced (:func:`previous_predict`: the squared distances from three temporaries, then the
exponential and the signal variance, each a new array) is kept here as the reference and
swapped in while it is timed. Alternating the two in the same process (process CPU time,
one BLAS thread):

- ``predict``: support sets of 400 and 1000 points, queries of 1 point, 120 points (the
  size of the rollout guard's batches) and 4096 points (one chunk): microseconds per call
  (medians of 7 alternations), ``speedup`` (previous / now) and ``max_rel_diff``, the
  largest |difference| of the two means relative to their largest |value|;
- ``gpmds_fit`` (not with ``quick``): GP-MDS fitted on the learning benchmark's loop (seed
  0, in m; the linear OD and SEDS, each fitted once and reused), 3 alternations: CPU
  seconds (the smallest of the 3), ratio, and ``same_model`` (the two fits keep the same
  support set and predict the same to 1e-12 of the largest velocity).
- ``cut``: the distances of GP-MDS's cut (the map scaled down near the crossings that join
  its zeros) computed directly for small batches against the previous code, always by the
  KD-tree (:func:`tree_cut_distances`), on SEDS + GP-MDS on the learning benchmark's loop (seed 0,
  in m; its map is cut): microseconds per ``_cut_factor`` call for 1, 20 and 120 query
  points (medians of 7 alternations; 2 with ``quick``) and, not with ``quick``, the fit and
  the kept map's rollouts from the held-out starts (``reproduce``, one point per call) with
  either, 3 alternations, CPU seconds (the smallest); ``same_bits``: equal factors, support
  sets, predictions and rollouts.
"""

from __future__ import annotations

import contextlib
import time

import numpy as np
from threadpoolctl import threadpool_limits

from emds_lab.learning.gp import IncrementalGP

from .ds import time_per_call


def _previous_predict(self: IncrementalGP, X: np.ndarray, return_std: bool = False):
    """``IncrementalGP.predict`` as it was before the cached, in-place kernel."""
    from scipy.linalg import solve_triangular

    X = np.asarray(X, dtype=float)
    mean = np.zeros((X.shape[0], self.n_outputs))
    std = np.full(X.shape[0], self.signal_std) if return_std else None
    if self._n == 0:
        return (mean, std) if return_std else mean
    B = self.X_
    for start in range(0, X.shape[0], 4096):
        sl = slice(start, start + 4096)
        A = X[sl]
        d2 = (np.sum(A * A, axis=1)[:, None] + np.sum(B * B, axis=1)[None, :] - 2.0 * A @ B.T)
        Ks = self.signal_std**2 * np.exp(-0.5 * np.maximum(d2, 0.0) / self.length_scale**2)
        mean[sl] = Ks @ self.alpha_
        if return_std:
            V = solve_triangular(self.L_, Ks.T, lower=True, check_finite=False)
            std[sl] = np.sqrt(np.maximum(self.signal_std**2 - np.sum(V * V, axis=0), 0.0))
    return (mean, std) if return_std else mean


@contextlib.contextmanager
def previous_predict():
    """Within the block every ``IncrementalGP.predict`` uses the previous formula."""
    now = IncrementalGP.predict
    IncrementalGP.predict = _previous_predict
    try:
        yield
    finally:
        IncrementalGP.predict = now


def _previous_cut_factor(self, Xin: np.ndarray) -> np.ndarray | None:
    """``GPMDS._cut_factor`` as it was before the direct distances: one KD-tree query."""
    tree = getattr(self, "_cut_tree", None)
    if tree is None:
        return None
    d, _ = tree.query(Xin)
    return 1.0 - (1.0 - self.cut_floor_) * np.exp(-0.5 * (d / self.cut_sigma_) ** 2)


@contextlib.contextmanager
def tree_cut_distances():
    """Within the block ``GPMDS._cut_factor`` is the previous one (:func:`_previous_cut_factor`:
    every distance from the KD-tree)."""
    from emds_lab.learning.gpmds import GPMDS

    now = GPMDS._cut_factor
    GPMDS._cut_factor = _previous_cut_factor
    try:
        yield
    finally:
        GPMDS._cut_factor = now


def _cpu(fn, repeat: int) -> float:
    return time_per_call(fn, repeat, clock=time.process_time)


def _least_cpu(fn, swap, label: str, rounds: int = 3) -> tuple[dict, dict]:
    """``fn()`` run ``rounds`` times as it is ("now") and inside ``swap()`` (``label``),
    alternately: ``({"now_s", label + "_s", "speedup"}, {side: its last result})``, the
    least process CPU seconds of each side and their ratio."""
    times: dict[str, list[float]] = {"now": [], label: []}
    results = {}
    for _ in range(rounds):
        for side in times:
            with swap() if side == label else contextlib.nullcontext():
                c0 = time.process_time()
                results[side] = fn()
                times[side].append(time.process_time() - c0)
    now, other = min(times["now"]), min(times[label])
    return {"now_s": now, f"{label}_s": other, "speedup": other / now}, results


def _predict_figures(quick: bool) -> dict:
    rng = np.random.default_rng(0)
    out = {}
    for n_support in ((100,) if quick else (400, 1000)):
        X, Y = rng.uniform(-1, 1, (n_support, 2)), rng.normal(size=(n_support, 2))
        gp = IncrementalGP.from_points(X, Y, 0.1, 1.0, 0.1)
        for n_query in ((1, 50) if quick else (1, 120, 4096)):
            Q = rng.uniform(-1.5, 1.5, (n_query, 2))
            now_mean = gp.predict(Q)
            with previous_predict():
                previous_mean = gp.predict(Q)
            repeat = max(3, int((2e4 if quick else 2e6) / (n_support * n_query)))
            times: dict[str, list[float]] = {"now": [], "previous": []}
            for _ in range(2 if quick else 7):
                times["now"].append(_cpu(lambda: gp.predict(Q), repeat))
                with previous_predict():
                    times["previous"].append(_cpu(lambda: gp.predict(Q), repeat))
            now, previous = np.median(times["now"]), np.median(times["previous"])
            out[f"support_{n_support}_query_{n_query}"] = {
                "now_us": now * 1e6, "previous_us": previous * 1e6,
                "speedup": previous / now,
                "max_rel_diff": float(np.max(np.abs(now_mean - previous_mean))
                                      / np.max(np.abs(previous_mean)))}
    return out


def _fit_figures() -> dict:
    from emds_lab.learning.demonstrations import stack_demonstrations
    from emds_lab.learning.gpmds import GPMDS
    from emds_lab.learning.seds import SEDS
    from emds_lab.learning.stable_linear import StableLinearDS
    from emds_lab.learning.synthetic import handwriting_demonstrations

    demos = handwriting_demonstrations("loop", np.random.default_rng(0), unit=1e-3)
    X, V, g = stack_demonstrations(demos[:4])
    P = np.vstack([d.pos for d in demos[4:]])
    out = {}
    for name, cls in (("linear", StableLinearDS), ("seds", SEDS)):
        od = cls().fit(X, V, g)
        fig, models = _least_cpu(lambda: GPMDS(od).fit(X, V, g), previous_predict, "previous")
        now, previous = models["now"].predict(P), models["previous"].predict(P)
        same = (np.array_equal(models["now"].support_, models["previous"].support_)
                and float(np.max(np.abs(now - previous))) <= 1e-12 * np.max(np.abs(now)))
        out[f"loop_{name}_gpmds"] = {**fig, "same_model": bool(same)}
    return out


def _cut_figures(quick: bool) -> dict:
    from emds_lab.learning.demonstrations import stack_demonstrations
    from emds_lab.learning.gpmds import GPMDS
    from emds_lab.learning.metrics import reproduce
    from emds_lab.learning.seds import SEDS
    from emds_lab.learning.synthetic import handwriting_demonstrations

    demos = handwriting_demonstrations("loop", np.random.default_rng(0), unit=1e-3)
    X, V, g = stack_demonstrations(demos[:4])
    od = SEDS().fit(X, V, g)
    model = GPMDS(od).fit(X, V, g)
    out: dict = {"n_cut_points": len(getattr(model, "cut_points_", ()))}
    if getattr(model, "_cut_tree", None) is None:
        return out  # no cut on this fit: nothing to compare
    P = np.vstack([d.pos for d in demos[4:]])
    same = True
    for n_query in (1, 20, 120):
        Q = model._inputs(P[:: max(1, len(P) // n_query)][:n_query])
        now_a = model._cut_factor(Q)
        with tree_cut_distances():
            tree_a = model._cut_factor(Q)
        same = same and bool(np.array_equal(now_a, tree_a))
        times: dict[str, list[float]] = {"now": [], "tree": []}
        for _ in range(2 if quick else 7):
            times["now"].append(_cpu(lambda: model._cut_factor(Q), 200))
            with tree_cut_distances():
                times["tree"].append(_cpu(lambda: model._cut_factor(Q), 200))
        now, tree = np.median(times["now"]), np.median(times["tree"])
        out[f"query_{n_query}"] = {"now_us": now * 1e6, "tree_us": tree * 1e6,
                                   "speedup": tree / now}
    if not quick:
        out["fit"], fitted = _least_cpu(lambda: GPMDS(od).fit(X, V, g), tree_cut_distances,
                                        "tree")
        out["reproduce"], paths = _least_cpu(lambda: reproduce(model.predict, demos[4:]),
                                             tree_cut_distances, "tree")
        a, b = fitted["now"], fitted["tree"]
        same = (same and np.array_equal(a.support_, b.support_)
                and np.array_equal(a.predict(P), b.predict(P))
                and all(np.array_equal(u, v) for u, v in zip(paths["now"], paths["tree"])))
    out["same_bits"] = bool(same)
    return out


def run(quick: bool = False, blas_threads: int | None = 1) -> dict:
    """Figures (JSON-able dict); ``quick``: one small support set, no fits."""
    with threadpool_limits(limits=blas_threads, user_api="blas"):
        out: dict = {"quick": quick, "predict": _predict_figures(quick)}
        if not quick:
            out["gpmds_fit"] = _fit_figures()
        out["cut"] = _cut_figures(quick)
    return out
