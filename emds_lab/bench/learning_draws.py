"""``emds-lab-bench learning_draws``: the learning benchmark over fresh draws of its data.

:mod:`.learning` measures one draw of the demonstrations per shape (seed 0), the draw the
learners were developed on. This draws each shape's 7 demonstrations again from seeds
never used in development (``--seeds``, default 100:110), in metres, and repeats the same
protocol (fit on demonstrations 0-3, test on 4-6, defaults only, 100 random starts, fit
times the least of 3 fits, one with ``quick``): per
draw the held-out velocity RMSE, DTW, convergence and fit time of every model, the cut
SEDS + GP-MDS makes in SEDS's velocity error, and the cuts of the references of
:mod:`.learning` (plain GP regression and the k-nearest-neighbour average of the training
demonstrations; ``E[xdot | x]`` from 700 demonstrations of other seeds). ``summary``
gives, per shape, the median, lowest and highest cut and how many draws meet each target,
or could (the bound's cut >= 30 %).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from emds_lab.learning.synthetic import SHAPES, handwriting_demonstrations

from .learning import (
    FIT_REPEATS,
    MODELS,
    _regression_floor,
    fit_and_evaluate,
    population_floor,
)

DEFAULT_SEEDS = (100, 110)


def _draw(shape: str, seed: int, n_starts: int, repeats: int = FIT_REPEATS) -> dict[str, Any]:
    demos = handwriting_demonstrations(shape, np.random.default_rng(seed), unit=1e-3)
    starts01 = np.random.default_rng(1).uniform(0.0, 1.0, (n_starts, 2))
    with threadpool_limits(limits=1, user_api="blas"):
        _, figures = fit_and_evaluate(demos, starts01, 1e-3, repeats)
        regression = _regression_floor(demos[:4], demos, demos[4:], in_sample=False)
        floor = {"gpr_train": regression["gpr_train"], "knn_train": regression["knn_train"],
                 "knn_train_k": regression["knn_train_k"],
                 "population": population_floor(shape, demos[4:], 1e-3)["population"]}
    seds = figures["seds"]["velocity_rmse"]
    return {"seed": seed, "models": figures, "floor": floor,
            "seds_gpmds_velocity_cut": 1.0 - figures["seds_gpmds"]["velocity_rmse"] / seds,
            "gpr_train_velocity_cut": 1.0 - floor["gpr_train"] / seds,
            "knn_train_velocity_cut": 1.0 - floor["knn_train"] / seds,
            "population_velocity_cut": 1.0 - floor["population"] / seds,
            "dtw_not_worse": figures["seds_gpmds"]["dtw"] <= figures["seds"]["dtw"] * (1 + 1e-9),
            "all_converge": all(figures[k]["converged"] == 1.0 for k in MODELS),
            "fit_s_max": max(figures[k]["fit_s"] for k in MODELS)}


def summarise(draws: list[dict[str, Any]]) -> dict[str, Any]:
    """Per-shape medians, ranges and counts over the draws of one shape."""
    def spread(key):
        v = np.array([d[key] for d in draws])
        return {"median": float(np.median(v)), "min": float(v.min()), "max": float(v.max())}

    return {"n_draws": len(draws),
            "seds_gpmds_velocity_cut": spread("seds_gpmds_velocity_cut"),
            "gpr_train_velocity_cut": spread("gpr_train_velocity_cut"),
            "knn_train_velocity_cut": spread("knn_train_velocity_cut"),
            "population_velocity_cut": spread("population_velocity_cut"),
            "velocity_cut_ge_30pct": sum(d["seds_gpmds_velocity_cut"] >= 0.3 for d in draws),
            "knn_train_cut_ge_30pct": sum(d["knn_train_velocity_cut"] >= 0.3 for d in draws),
            "population_cut_ge_30pct": sum(d["population_velocity_cut"] >= 0.3 for d in draws),
            "dtw_not_worse": sum(d["dtw_not_worse"] for d in draws),
            "all_converge": sum(d["all_converge"] for d in draws),
            "fit_under_2s": sum(d["fit_s_max"] < 2.0 for d in draws),
            "fit_s_max": spread("fit_s_max")}


def run(quick: bool = False, seeds: tuple[int, int] | None = None,
        jobs: int = 2) -> dict[str, Any]:
    """The draws and their summary; ``quick``: the S-curve, one draw, 20 random starts."""
    from joblib import Parallel, delayed

    first, stop = seeds if seeds is not None else DEFAULT_SEEDS
    shapes = ["s_curve"] if quick else list(SHAPES)
    seed_list = [first] if quick else list(range(first, stop))
    n_starts = 20 if quick else 100
    work = [(shape, seed) for shape in shapes for seed in seed_list]
    results = Parallel(n_jobs=1 if quick else jobs, backend="loky")(
        delayed(_draw)(shape, seed, n_starts, 1 if quick else FIT_REPEATS)
        for shape, seed in work)
    draws = {shape: [r for (s, _), r in zip(work, results) if s == shape] for shape in shapes}
    return {"quick": quick, "seeds": [first, stop], "n_random_starts": n_starts,
            "draws": draws, "summary": {s: summarise(d) for s, d in draws.items()}}
