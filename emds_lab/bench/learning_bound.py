"""``emds-lab-bench learning_bound``: can the learning benchmark's 30 % cut be reached on its
data, and by which learner?

The issue's target is a cut of 30 % in SEDS's held-out velocity error by SEDS + GP-MDS,
fitted on 4 demonstrations and tested on 3. Two things bound such a cut:

- ``population``: the data themselves. Among all first-order autonomous fields,
  ``E[xdot | x]`` under the benchmark's generator has the least expected squared error on
  new demonstrations (the time warping puts several speeds at one place, and no field of
  the position alone can tell them apart). Its error on the benchmark's own test
  demonstrations (seed 0, in m) is estimated as in :func:`.learning.population_floor`,
  by distance-weighted k-nearest-neighbour regression, here from 700, 1,400 and 2,800 fresh
  demonstrations, k from :data:`K_GRID` (twice the benchmark's largest) on 70 others. A cut
  that does not grow with the demonstrations is an estimate that has converged: no
  autonomous field can be expected to cut more on that draw, however it is learned.
- ``references``: what the same 4 training demonstrations give learners that are not
  bound to GP-MDS's form ``M(x) f(x)``, on seed 0 and on the reporting draws (``--seeds``
  of :mod:`.learning_draws`, default 100-109): plain GP regression of the velocity
  (``gpr_train``), SEDS plus GP regression of its residual ``xdot - f(x)``
  (``seds_residual``, :func:`.learning.residual_regression`: the OD as prior mean, an
  additive and unconstrained correction), the k-nearest-neighbour average
  (``knn_train``), beside SEDS + GP-MDS (``seds_gpmds``). None but GP-MDS is a stable DS.

``summary`` per shape: the median, lowest and highest cut of each reference over the
reporting draws and how many reach 30 %. ``quick``: the S-curve, 70 and 140 demonstrations
for the bound, seed 0 only.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from emds_lab.learning.demonstrations import stack_demonstrations
from emds_lab.learning.gpmds import GPMDS
from emds_lab.learning.seds import SEDS
from emds_lab.learning.synthetic import SHAPES, handwriting_demonstrations

from .learning import _population_model, _regression_floor, _rmse, residual_regression
from .learning_draws import DEFAULT_SEEDS

BENCHMARK_SEED = 0
N_DRAWS = (100, 200, 400)  # population draws of 7 demonstrations: 700, 1,400, 2,800
K_GRID = (20, 40, 80, 160, 320, 640, 1280, 2560)
REFERENCES = ("seds_gpmds", "gpr_train", "seds_residual", "knn_train")
_UNIT = 1e-3  # the benchmark's data in m


def _demos(shape: str, seed: int):
    return handwriting_demonstrations(shape, np.random.default_rng(seed), unit=_UNIT)


def _population(shape: str, n_draws: int, k_grid: tuple[int, ...]) -> dict[str, Any]:
    """The bound's estimate from ``n_draws`` draws on the benchmark's test demonstrations
    (its ``velocity_cut`` is added by :func:`run`, from the benchmark draw's SEDS)."""
    with threadpool_limits(limits=1, user_api="blas"):
        # not through the cache: up to 2,800 demonstrations, used once
        model = _population_model.__wrapped__(shape, _UNIT, n_draws, k_grid)
        Xt, Vt, _ = stack_demonstrations(_demos(shape, BENCHMARK_SEED)[4:])
        err = _rmse(model.predict(Xt), Vt)
    return {"n_demos": 7 * int(n_draws), "k": int(model.n_neighbors),
            "k_at_grid_top": bool(model.n_neighbors == max(k_grid)),
            "validation_rmse": float(model.validation_rmse_), "velocity_rmse": err}


def _references(shape: str, seed: int) -> dict[str, Any]:
    """Every reference's held-out velocity RMSE (m/s) and its cut in SEDS's, on one draw."""
    demos = _demos(shape, seed)
    train, test = demos[:4], demos[4:]
    X, V, g = stack_demonstrations(train)
    Xt, Vt, _ = stack_demonstrations(test)
    with threadpool_limits(limits=1, user_api="blas"):
        od = SEDS().fit(X, V, g)
        floor = _regression_floor(train, demos, test, in_sample=False)
        rmse = {"seds": _rmse(od.predict(Xt), Vt),
                "seds_gpmds": _rmse(GPMDS(od).fit(X, V, g).predict(Xt), Vt),
                "gpr_train": floor["gpr_train"],
                "seds_residual": residual_regression(od, train, test),
                "knn_train": floor["knn_train"]}
    return {"seed": seed, "velocity_rmse": rmse,
            **{f"{k}_velocity_cut": 1.0 - rmse[k] / rmse["seds"] for k in REFERENCES}}


def summarise(draws: list[dict[str, Any]]) -> dict[str, Any]:
    """Per reference: median, lowest and highest cut over the draws, and how many reach 30 %."""
    out: dict[str, Any] = {"n_draws": len(draws)}
    for k in REFERENCES:
        v = np.array([d[f"{k}_velocity_cut"] for d in draws])
        out[k] = {"median": float(np.median(v)), "min": float(v.min()), "max": float(v.max()),
                  "draws_ge_30pct": int(np.sum(v >= 0.3))}
    return out


def run(quick: bool = False, seeds: tuple[int, int] | None = None,
        jobs: int = 2) -> dict[str, Any]:
    """The bound's estimates and the references per shape (see the module docstring)."""
    from joblib import Parallel, delayed

    shapes = ["s_curve"] if quick else list(SHAPES)
    n_draws = (10, 20) if quick else N_DRAWS
    k_grid = K_GRID[:5] if quick else K_GRID
    first, stop = seeds if seeds is not None else DEFAULT_SEEDS
    draw_seeds = [] if quick else list(range(first, stop))
    n_jobs = 1 if quick else jobs
    bound = Parallel(n_jobs=n_jobs, backend="loky")(
        delayed(_population)(shape, n, k_grid) for shape in shapes for n in n_draws)
    work = [(shape, seed) for shape in shapes for seed in [BENCHMARK_SEED, *draw_seeds]]
    refs = Parallel(n_jobs=n_jobs, backend="loky")(
        delayed(_references)(shape, seed) for shape, seed in work)
    out: dict[str, Any] = {"quick": quick, "benchmark_seed": BENCHMARK_SEED,
                           "seeds": [first, stop] if draw_seeds else [],
                           "k_grid": list(k_grid), "shapes": {}}
    for i, shape in enumerate(shapes):
        mine = [r for (s, _), r in zip(work, refs) if s == shape]
        seds = mine[0]["velocity_rmse"]["seds"]  # the benchmark draw's SEDS, fitted once
        population = [{**p, "velocity_cut": 1.0 - p["velocity_rmse"] / seds}
                      for p in bound[i * len(n_draws):(i + 1) * len(n_draws)]]
        out["shapes"][shape] = {
            "population": population,
            "benchmark_draw": mine[0],
            "draws": mine[1:],
            "summary": summarise(mine[1:]) if mine[1:] else None}
    return out
