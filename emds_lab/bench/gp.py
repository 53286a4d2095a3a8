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


def _cpu(fn, repeat: int) -> float:
    return time_per_call(fn, repeat, clock=time.process_time)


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
        times: dict[str, list[float]] = {"now": [], "previous": []}
        models = {}
        for _ in range(3):
            for label in ("now", "previous"):
                with previous_predict() if label == "previous" else contextlib.nullcontext():
                    c0 = time.process_time()
                    models[label] = GPMDS(od).fit(X, V, g)
                    times[label].append(time.process_time() - c0)
        now, previous = models["now"].predict(P), models["previous"].predict(P)
        same = (np.array_equal(models["now"].support_, models["previous"].support_)
                and float(np.max(np.abs(now - previous))) <= 1e-12 * np.max(np.abs(now)))
        out[f"loop_{name}_gpmds"] = {"now_s": min(times["now"]),
                                     "previous_s": min(times["previous"]),
                                     "speedup": min(times["previous"]) / min(times["now"]),
                                     "same_model": bool(same)}
    return out


def run(quick: bool = False, blas_threads: int | None = 1) -> dict:
    """Figures (JSON-able dict); ``quick``: one small support set, no fits."""
    with threadpool_limits(limits=blas_threads, user_api="blas"):
        out: dict = {"quick": quick, "predict": _predict_figures(quick)}
        if not quick:
            out["gpmds_fit"] = _fit_figures()
    return out
