"""``emds-lab-bench learning_spread``: how much the learning benchmark's figures depend on
SEDS's random start, and how much GP-MDS's choice of hyper-parameters leaves unused.

:mod:`.learning` and :mod:`.learning_draws` fit each model once per draw, with the default
``SEDS(random_state=0)``. This measures, on the development draws (seeds 200-209 of each
shape, in metres: the draws the learners were developed on, neither seed 0 nor the
reporting draws 100-109; fit on demonstrations 0-3, test on 4-6, defaults otherwise):

- ``states``: for ``SEDS(random_state=r)``, r in :data:`STATES`, and GP-MDS on each:
  the number of components, the held-out velocity RMSE (m/s) of SEDS and of SEDS +
  GP-MDS, and the cut GP-MDS makes in SEDS's error. The random state seeds the mixture
  starts of the selection of K and of the final fit, nothing else. And
  ``seds_mean_field_velocity_rmse``: the held-out velocity RMSE of the mean of those SEDS
  fields (they share the attractor and ``|x - x*|^2`` decreases along each, so along
  their mean too: a stable field, though not a SEDS).
- ``grid`` (on the default SEDS, random state 0): the held-out cut of the map GP-MDS
  keeps (``chosen``) and, in hindsight, of each candidate of its validation (the
  marginal-likelihood choice and the grid of length scales and noise stds) built on all 4
  training demonstrations at full strength, with no cut and no guard, and scored on the
  test demonstrations: ``best`` is what a perfect choice among them would give. And the
  cut of the k-nearest-neighbour average of the training demonstrations
  (:func:`.learning.knn_floor`).

``summary`` per shape: how often K depends on the random state, the spread of the errors
and cuts over the random states (the largest over the smallest error, per draw), and the
medians of the ``grid`` cuts; per draw, over the states' mean SEDS error, the error of
their mean field (``seds_mean_field_over_mean_rmse``) and of the default state's fit
(``seds_state0_over_mean_rmse``).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from emds_lab.learning.demonstrations import stack_demonstrations
from emds_lab.learning.gpmds import GPMDS
from emds_lab.learning.seds import SEDS
from emds_lab.learning.synthetic import SHAPES, handwriting_demonstrations

from .learning import _rmse, knn_floor

DEVELOPMENT_SEEDS = range(200, 210)
STATES = (0, 1, 2, 3)


def _hindsight(gp: GPMDS, X, V, g, Xt, Vt) -> list[dict[str, float]]:
    """Each validation candidate of the fitted ``gp`` built on all of (X, V) at full
    strength, no cut, no guard (the kept identity radius), and its held-out RMSE on
    (Xt, Vt). On a copy: ``gp`` is not changed."""
    m = copy.deepcopy(gp)
    F, tg, Y = m._training_targets(X, V, g)
    out = []
    for c in m.validation_["candidates"]:
        hp = (c["length_scale"], c["signal_std"], c["noise_std"])
        m._set_cut(np.empty((0, X.shape[1])), 1.0, 1.0)
        m._build(X, V, F, Y, tg.valid, g, hp)
        out.append({"length_scale_over_L": hp[0] / m.data_length_scale_,
                    "noise_over_signal": hp[2] / hp[1],
                    "velocity_rmse": _rmse(m.predict(Xt), Vt)})
    return out


def _draw(shape: str, seed: int, states=STATES) -> dict[str, Any]:
    demos = handwriting_demonstrations(shape, np.random.default_rng(seed), unit=1e-3)
    X, V, g = stack_demonstrations(demos[:4])
    Xt, Vt, _ = stack_demonstrations(demos[4:])
    rows, grid, fields = [], None, []
    with threadpool_limits(limits=1, user_api="blas"):
        for r in states:
            od = SEDS(random_state=r).fit(X, V, g)
            gp = GPMDS(od).fit(X, V, g)
            fields.append(od.predict(Xt))
            e_od, e_gp = _rmse(fields[-1], Vt), _rmse(gp.predict(Xt), Vt)
            rows.append({"random_state": r, "n_components": int(od.n_components_),
                         "seds_velocity_rmse": e_od, "seds_gpmds_velocity_rmse": e_gp,
                         "velocity_cut": 1.0 - e_gp / e_od})
            if r == 0:
                cands = _hindsight(gp, X, V, g, Xt, Vt)
                best = min(range(len(cands)), key=lambda i: cands[i]["velocity_rmse"])
                knn, k = knn_floor(demos[:4], demos[4:])
                chosen = gp.validation_["chosen"]
                grid = {"chosen": chosen if isinstance(chosen, int) else str(chosen),
                        "chosen_velocity_cut": 1.0 - e_gp / e_od,
                        "best": best,
                        "best_velocity_cut": 1.0 - cands[best]["velocity_rmse"] / e_od,
                        "candidates": cands,
                        "knn_train_velocity_cut": 1.0 - knn / e_od, "knn_train_k": k}
    return {"seed": seed, "states": rows, "grid": grid,
            "seds_mean_field_velocity_rmse": _rmse(np.mean(fields, axis=0), Vt)}


def summarise(draws: list[dict[str, Any]]) -> dict[str, Any]:
    """Per-shape counts, spreads over the random states and medians of the grid cuts."""
    def ratio(d, key):
        v = [s[key] for s in d["states"]]
        return max(v) / min(v)

    seds_ratio = [ratio(d, "seds_velocity_rmse") for d in draws]
    gp_ratio = [ratio(d, "seds_gpmds_velocity_rmse") for d in draws]
    cuts = [[s["velocity_cut"] for s in d["states"]] for d in draws]
    grid = [d["grid"] for d in draws if d["grid"] is not None]
    gain = [x["best_velocity_cut"] - x["chosen_velocity_cut"] for x in grid]
    state_mean = [np.mean([s["seds_velocity_rmse"] for s in d["states"]]) for d in draws]
    mean_field = [d["seds_mean_field_velocity_rmse"] / m for d, m in zip(draws, state_mean)]
    state0 = [d["states"][0]["seds_velocity_rmse"] / m for d, m in zip(draws, state_mean)]

    def med(v):
        return float(np.median(v))

    return {
        "n_draws": len(draws), "n_states": len(draws[0]["states"]),
        "draws_whose_k_depends_on_the_state":
            sum(len({s["n_components"] for s in d["states"]}) > 1 for d in draws),
        "seds_rmse_max_over_min": {"median": med(seds_ratio), "max": max(seds_ratio)},
        "seds_gpmds_rmse_max_over_min": {"median": med(gp_ratio), "max": max(gp_ratio)},
        # per draw, over the mean error of the states' SEDS fits: their mean field's error
        # and the default state's
        "seds_mean_field_over_mean_rmse": {"median": med(mean_field), "max": max(mean_field)},
        "seds_state0_over_mean_rmse": {"median": med(state0), "max": max(state0)},
        "velocity_cut_range": {"median": med([max(c) - min(c) for c in cuts]),
                               "max": max(max(c) - min(c) for c in cuts)},
        "velocity_cut_median_all_states": med([x for c in cuts for x in c]),
        "fits_with_cut_ge_30pct": sum(x >= 0.3 for c in cuts for x in c),
        "n_fits": sum(len(c) for c in cuts),
        "draws_with_cut_ge_30pct_for_some_state": sum(max(c) >= 0.3 for c in cuts),
        "grid": {"chosen_velocity_cut_median": med([x["chosen_velocity_cut"] for x in grid]),
                 "best_velocity_cut_median": med([x["best_velocity_cut"] for x in grid]),
                 "best_minus_chosen": {"median": med(gain), "max": max(gain)},
                 "best_cut_ge_30pct": sum(x["best_velocity_cut"] >= 0.3 for x in grid),
                 "chosen_cut_ge_30pct": sum(x["chosen_velocity_cut"] >= 0.3 for x in grid),
                 "knn_train_velocity_cut_median":
                     med([x["knn_train_velocity_cut"] for x in grid])},
    }


def run(quick: bool = False, jobs: int = 2) -> dict[str, Any]:
    """The draws and their summary; ``quick``: the S-curve's first development draw and
    random states 0 and 1."""
    from joblib import Parallel, delayed

    shapes = ["s_curve"] if quick else list(SHAPES)
    seeds = [DEVELOPMENT_SEEDS[0]] if quick else list(DEVELOPMENT_SEEDS)
    states = STATES[:2] if quick else STATES
    work = [(shape, seed) for shape in shapes for seed in seeds]
    results = Parallel(n_jobs=1 if quick else jobs, backend="loky")(
        delayed(_draw)(shape, seed, states) for shape, seed in work)
    draws = {shape: [r for (s, _), r in zip(work, results) if s == shape] for shape in shapes}
    return {"quick": quick, "seeds": [seeds[0], seeds[-1] + 1], "random_states": list(states),
            "draws": draws, "summary": {s: summarise(d) for s, d in draws.items()}}
