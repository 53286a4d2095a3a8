"""Cost of learning and of querying learned models (SEDS, GP-MDS); part of `learning`.

``run()`` fits SEDS (K = 3, 2-D, on the synthetic curved-field demonstrations) and
GP-MDS on top of a linear OD with the support set forced to 100, 300 and 1000 points
(the dense support with ``max_support``, no validation; a run that keeps another number
raises),
and times:

- ``*_fit_s``: one fit;
- ``*_query_us``: one ``EMDS.velocity(x, s)`` call on a single point (what a 1 kHz
  control loop pays), median of repeated calls;
- ``*_batch_1e5_s``: one ``EMDS.velocity`` call on 10^5 points (field plots, particle
  sweeps).

BLAS is limited to one thread while timing (``blas_threads``): the products of these
models are small, and on a loaded machine BLAS threads contend for the cores and make them
slower. Prints nothing.
"""

from __future__ import annotations

import time

import numpy as np
from threadpoolctl import threadpool_limits

from emds_lab.ds import EMDS, LinearDS
from emds_lab.learning.demonstrations import stack_demonstrations
from emds_lab.learning.gpmds import GPMDS
from emds_lab.learning.seds import SEDS
from emds_lab.learning.synthetic import CurvedDS, make_demonstrations


def _demos(n_demos: int, n_steps: int, rng: np.random.Generator):
    ang = np.linspace(0, 2 * np.pi, n_demos, endpoint=False) + 0.1
    starts = np.column_stack([np.cos(ang), np.sin(ang)])
    return make_demonstrations(CurvedDS(np.zeros(2), curl=2.0), starts, 0.01, n_steps,
                               noise_std=0.002, rng=rng)


def _query_cost(emds: EMDS, n_query: int, n_batch: int, rng: np.random.Generator) -> tuple:
    pts = rng.uniform(-1, 1, (n_query, 2))
    s = np.array([0.5])
    times = []
    for x in pts:
        t0 = time.perf_counter()
        emds.velocity(x, s)
        times.append(time.perf_counter() - t0)
    batch = rng.uniform(-1, 1, (n_batch, 2))
    t0 = time.perf_counter()
    emds.velocity(batch, s)
    batch_s = time.perf_counter() - t0
    return float(np.median(times) * 1e6), batch_s


def run(quick: bool = False, blas_threads: int | None = 1) -> dict:
    """Benchmark figures (JSON-able dict); ``quick`` shrinks the sizes for smoke tests."""
    rng = np.random.default_rng(0)
    n_query = 50 if quick else 500
    n_batch = 10**4 if quick else 10**5
    sizes = (100, 300) if quick else (100, 300, 1000)
    out: dict = {"quick": quick, "blas_threads": blas_threads, "batch_points": n_batch}
    with threadpool_limits(limits=blas_threads, user_api="blas"):
        demos = _demos(12, 100 if quick else 400, rng)
        X, Xdot, groups = stack_demonstrations(demos)
        out["seds_points"] = int(X.shape[0])
        t0 = time.perf_counter()
        seds = SEDS(n_components=3, max_iter=100 if quick else 500).fit(X, Xdot, groups)
        out["seds_fit_s"] = time.perf_counter() - t0
        out["seds_n_iter"] = seds.n_iter_
        q, b = _query_cost(EMDS(seds), n_query, n_batch, rng)
        out["seds_query_us"], out["seds_batch_s"] = q, b
        od = LinearDS(np.eye(2), np.zeros(2))
        for n in sizes:
            # validate=False: the support set is forced, not judged (with the default
            # guards the 300- and 1000-point maps were refused and the figures measured
            # a model with no support point); the dense support (the default) of n points
            model = GPMDS(od, length_scale=0.1, noise_std=0.1, max_support=n, validate=False)
            t0 = time.perf_counter()
            model.fit(X, Xdot, groups)
            out[f"gpmds_{n}_fit_s"] = time.perf_counter() - t0
            out[f"gpmds_{n}_support"] = model.n_support_
            if model.n_support_ != n:
                raise RuntimeError(f"learning_cost: GP-MDS kept {model.n_support_} support "
                                   f"points, not the {n} this figure is for")
            q, b = _query_cost(model.as_emds(), n_query, n_batch, rng)
            out[f"gpmds_{n}_query_us"], out[f"gpmds_{n}_batch_s"] = q, b
    return out
