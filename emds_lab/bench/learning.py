"""``emds-lab-bench learning``: the learners on handwriting-like 2-D shapes, in mm and in m,
and on human-like 3-D reaching motions, in m (``tasks_3d``, :func:`run_3d`).

For each shape family of :func:`emds_lab.learning.synthetic.handwriting_demonstrations`
(a loop, sharp corners, an S-curve; 7 noisy, time-warped demonstrations each), fit on
demonstrations 0-3 and test on 4-6, with default hyper-parameters only, for the models
``linear`` (StableLinearDS), ``seds`` (SEDS), ``seds_gpmds`` (GP-MDS on that SEDS) and
``linear_gpmds`` (GP-MDS on the linear fit). Figures per model and shape:

- ``velocity_rmse``: held-out velocity RMSE (m/s);
- ``direction_error``: mean ``|1 - cos|`` between predicted and demonstrated velocity;
- ``dtw``: mean DTW distance (m) of RK4 rollouts at the demos' step from the held-out
  starts to the held-out demonstrations;
- ``converged``: fraction of random starts (uniform in the data's bounding box doubled
  about its centre) that come within 1 % of the data's extent from the attractor, run as a
  controller runs the field: explicit Euler at ``CONTROL_DT`` (60 Hz), at most
  ``MAX_STEPS`` = 30,000 steps (``arrival_s``: the latest arrival of those that converged);
  the GP-MDS rows are fitted with that step as their guard's (``guard_dt``);
- ``regression_floor``: held-out velocity RMSE (m/s) of plain GP regression of velocity
  on position, fitted on the training demonstrations (``gpr_train``) and, in-sample, on
  all 7 (``gpr_all``): how far any smooth autonomous field can go on these test points
  (the time warping gives one place different speeds in different demonstrations);
  ``knn_train``: the k-nearest-neighbour average of the training demonstrations
  (:func:`knn_floor`), what the same 4 demonstrations give a plain local average; and
  ``population``: the error of ``E[xdot | x]`` under the generator itself, estimated from
  700 fresh demonstrations (:func:`population_floor`), the most any first-order autonomous
  field could cut, however many demonstrations it had (``targets``:
  ``population_velocity_cut``);
- ``speed_dispersion``: how differently the 7 demonstrations move through the same place
  (:func:`emds_lab.learning.metrics.speed_dispersion`; ``emds-lab-bench lasa`` gives the
  same figure for the real handwriting data);
- ``fit_s``: fit time as process CPU time (the GP-MDS rows include their OD's fit), one
  BLAS thread: CPU time, not wall time, because the shared machine is often loaded many
  times over; ``fit_wall_s`` is the wall time. Each model is fitted ``FIT_REPEATS`` = 3
  times (one with ``quick``), to the same model; ``fit_s`` is the least CPU time and
  ``fit_s_runs`` all of them (on a shared machine one fit's time moves by 1.5x between
  runs of the same arithmetic).

Everything is computed in mm and in m (figures converted to m); ``mm_vs_m_max_rel_diff``
is the largest relative difference between the two. ``targets`` says whether the benchmark's
targets hold (:func:`_targets`). The query-cost figures of :mod:`.learning_cost` are
under ``cost``.
"""

from __future__ import annotations

import functools
import time

import numpy as np
from threadpoolctl import threadpool_limits

from emds_lab.learning.convergence import converges
from emds_lab.learning.demonstrations import stack_demonstrations
from emds_lab.learning.gpmds import GPMDS
from emds_lab.learning.metrics import dtw_distance, reproduce, speed_dispersion
from emds_lab.learning.seds import SEDS
from emds_lab.learning.stable_linear import StableLinearDS
from emds_lab.learning.synthetic import (
    SHAPES,
    TASKS_3D,
    handwriting_demonstrations,
    reaching_demonstrations,
)

from . import learning_cost

MODELS = ("linear", "seds", "seds_gpmds", "linear_gpmds")
_FLOOR_RMSE = ("gpr_train", "gpr_all", "knn_train", "population")  # entries in m/s
_KNN_GRID = (5, 10, 20, 40)  # k of the training demonstrations' local average (knn_train)
UNITS = {"mm": 1.0, "m": 1e-3}
CONTROL_DT = 1.0 / 60.0  # the controllers' period the fields are checked at (60 Hz)
MAX_STEPS = 30_000  # the most steps a random start may take to converge
FIT_REPEATS = 3  # fits per model whose least CPU time is ``fit_s`` (see the module docstring)


def _rmse(P: np.ndarray, V: np.ndarray) -> float:
    """Velocity RMSE: the root of the mean squared norm of the difference."""
    return float(np.sqrt(np.mean(np.sum((P - V) ** 2, axis=1))))


def _timed(fit):
    c0, w0 = time.process_time(), time.perf_counter()
    model = fit()
    return model, (time.process_time() - c0, time.perf_counter() - w0)


def _fit_models(train, repeats: int = FIT_REPEATS) -> dict:
    """``{name: (model, (cpu_s, wall_s, cpu_runs))}``: each OD and its GP-MDS fitted
    ``repeats`` times, in turn; the times are those of the run with the least CPU time
    (a GP-MDS row: its OD's fit plus its own, run by run), ``cpu_runs`` all of them. The
    fits are deterministic: a repeat that predicts differently raises RuntimeError."""
    X, V, g = stack_demonstrations(train)
    out = {}
    for name, cls in (("linear", StableLinearDS), ("seds", SEDS)):
        runs = []
        for _ in range(max(1, int(repeats))):
            od, od_s = _timed(lambda: cls().fit(X, V, g))
            gp, gp_s = _timed(lambda: GPMDS(od, guard_dt=CONTROL_DT).fit(X, V, g))
            runs.append((od, od_s, gp, (od_s[0] + gp_s[0], od_s[1] + gp_s[1])))
        for r in runs[1:]:
            for i in (0, 2):
                if not np.array_equal(r[i].predict(X[:50]), runs[0][i].predict(X[:50])):
                    raise RuntimeError(f"{name}: a repeated fit predicts differently")
        for key, i in ((name, 1), (f"{name}_gpmds", 3)):
            best = min(runs, key=lambda r: r[i][0])
            out[key] = (runs[0][i - 1], (*best[i], [r[i][0] for r in runs]))
    return out


def _regression_floor(train, demos, test, in_sample: bool = True) -> dict:
    """Held-out velocity RMSE (m/s, before unit conversion) of plain GP regression of
    velocity on position (scikit-learn, RBF + white noise by marginal likelihood on
    standardised data, every 2nd point): ``gpr_train`` fitted on the training
    demonstrations (an unconstrained, not stable, learner: what the data allow), and
    ``gpr_all`` fitted on all demonstrations including the test ones (in-sample: an
    optimistic floor of any smooth autonomous field on the test points, set by the time
    warping and noise that make the speed at one place differ between demonstrations;
    skipped when ``in_sample`` is False); and ``knn_train`` (k in ``knn_train_k``) of
    :func:`knn_floor`."""
    Xt, Vt, _ = stack_demonstrations(test)
    out = {}
    for name, fit_on in (("gpr_train", train), ("gpr_all", demos))[:2 if in_sample else 1]:
        X, V, _ = stack_demonstrations(fit_on)
        out[name] = _rmse(_gp_regression(X, V, Xt), Vt)
    out["knn_train"], out["knn_train_k"] = knn_floor(train, test)
    return out


def _gp_regression(X: np.ndarray, Y: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Plain GP regression of Y on X (scikit-learn, RBF + white noise by marginal
    likelihood, inputs over ``std(X)`` and outputs over ``std(Y)``, every 2nd point),
    evaluated at Q: the references' regression (:func:`_regression_floor`)."""
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    xs, ys = float(np.std(X)), float(np.std(Y))
    kernel = ConstantKernel() * RBF(0.3, (1e-3, 10.0)) + WhiteKernel(1e-2, (1e-6, 1.0))
    gpr = GaussianProcessRegressor(kernel).fit(np.round(X[::2] / xs, 9),
                                               np.round(Y[::2] / ys, 9))
    return gpr.predict(Q / xs) * ys


def knn_floor(train, test) -> tuple[float, int]:
    """``(held-out velocity RMSE, k)`` of the plainest local average: the mean velocity of
    the k training points nearest in position (scikit-learn ``KNeighborsRegressor``), k
    from ``_KNN_GRID`` by leave-one-demonstration-out RMSE on the training demonstrations.
    Not a stable DS: what the same training demonstrations give a learner that averages
    them where they pass, with no model of the field between them."""
    from sklearn.neighbors import KNeighborsRegressor

    X, V, g = stack_demonstrations(train)
    Xt, Vt, _ = stack_demonstrations(test)
    ids = list(dict.fromkeys(g.tolist()))

    def lodo(k):
        return np.mean([_rmse(KNeighborsRegressor(k).fit(X[g != i], V[g != i])
                              .predict(X[g == i]), V[g == i]) for i in ids])

    k = min(_KNN_GRID, key=lodo) if len(ids) >= 2 else _KNN_GRID[1]
    return _rmse(KNeighborsRegressor(k).fit(X, V).predict(Xt), Vt), int(k)


# the population floor: demonstrations from seeds apart from the benchmark's (seed 0)
_POPULATION_SEEDS = range(10_000, 10_100)  # 100 draws of 7: 700 demonstrations
_VALIDATION_SEEDS = range(50_000, 50_010)  # 70 more, to choose k
_K_GRID = (20, 40, 80, 160, 320, 640, 1280)


def population_floor(shape: str, test, unit: float = 1.0) -> dict:
    """The best a first-order autonomous field that has not seen the test demonstrations
    can be expected to do on the test points of ``shape``: the velocity error (units of
    the demos) of ``E[xdot | x]`` under the benchmark's own generator, estimated by
    distance-weighted k-nearest-neighbour regression on 700 fresh demonstrations (seeds
    ``_POPULATION_SEEDS``, never the benchmark's), k chosen from ``_K_GRID`` on 70 others
    (``_VALIDATION_SEEDS``). Not a stable DS and not learnable from 4 demonstrations: an
    upper bound on the cut a learner can be expected to reach."""
    knn = _population_model(shape, unit)
    Xt, Vt, _ = stack_demonstrations(test)
    return {"population": _rmse(knn.predict(Xt), Vt), "population_k": knn.n_neighbors,
            "population_n_demos": 7 * len(_POPULATION_SEEDS)}


@functools.lru_cache(maxsize=8)
def _population_model(shape: str, unit: float, n_draws: int = len(_POPULATION_SEEDS),
                      k_grid: tuple[int, ...] = _K_GRID):
    """The k-nearest-neighbour estimate of ``E[xdot | x]`` of :func:`population_floor`,
    from the first ``n_draws`` (of 7 demonstrations each) of seeds 10,000 on, k from
    ``k_grid`` on the ``_VALIDATION_SEEDS``. Its ``validation_rmse_`` is that of the chosen
    k on those."""
    from sklearn.neighbors import KNeighborsRegressor

    def draw(seeds):
        return stack_demonstrations([d for s in seeds for d in handwriting_demonstrations(
            shape, np.random.default_rng(s), unit=unit)])[:2]

    X, V = draw(range(_POPULATION_SEEDS.start, _POPULATION_SEEDS.start + int(n_draws)))
    Xv, Vv = draw(_VALIDATION_SEEDS)
    # every k from one neighbour query at the largest (in chunks of 4,096 points): the same
    # predictions, to the last bit, as one KNeighborsRegressor per k, in about half the time
    widest = KNeighborsRegressor(max(k_grid), weights="distance").fit(X, V)
    preds = {k: np.empty_like(Vv) for k in k_grid}
    for a in range(0, len(Xv), 4096):
        dist, ind = widest.kneighbors(Xv[a:a + 4096])
        for k in k_grid:
            preds[k][a:a + 4096] = _distance_weighted(np.ascontiguousarray(dist[:, :k]),
                                                      ind[:, :k], V)
    errors = {k: _rmse(preds[k], Vv) for k in k_grid}
    k = min(k_grid, key=errors.__getitem__)
    model = KNeighborsRegressor(k, weights="distance").fit(X, V)
    model.validation_rmse_ = errors[k]
    return model


def _distance_weighted(dist: np.ndarray, ind: np.ndarray, V: np.ndarray) -> np.ndarray:
    """``KNeighborsRegressor(weights="distance").predict`` from its neighbours (scikit-learn
    1.x's arithmetic: weights 1 / d, a query on a training point takes that point's value)."""
    with np.errstate(divide="ignore"):
        w = 1.0 / dist
    at_point = np.isinf(w)
    rows = np.any(at_point, axis=1)
    w[rows] = at_point[rows]
    out = np.empty((len(dist), V.shape[1]))
    denom = np.sum(w, axis=1)
    for j in range(V.shape[1]):
        out[:, j] = np.sum(V[ind, j] * w, axis=1) / denom
    return out


def _evaluate(model, fit_s, test, all_pos, starts01, duration, unit) -> dict:
    Xt, Vt, _ = stack_demonstrations(test)
    P = model.predict(Xt)
    cos = np.sum(P * Vt, axis=1) / np.maximum(
        np.linalg.norm(P, axis=1) * np.linalg.norm(Vt, axis=1), 1e-300)
    dtw = [dtw_distance(r, d.pos) for r, d in zip(reproduce(model.predict, test), test)]
    lo, hi = all_pos.min(axis=0), all_pos.max(axis=0)
    centre, half = 0.5 * (lo + hi), (hi - lo)  # doubled box: half-width = full extent
    extent = float(np.max(hi - lo))
    X0 = centre + (2.0 * starts01 - 1.0) * half
    attractor = model.od.attractor if isinstance(model, GPMDS) else model.attractor
    report = converges(model, X0, CONTROL_DT, attractor=attractor, tolerance=0.01 * extent,
                       max_steps=MAX_STEPS, method="euler", stop_early=duration)
    to_m = 1e-3 / unit
    arrived = report.time[report.reached]
    return {"velocity_rmse": _rmse(P, Vt) * to_m,
            "direction_error": float(np.mean(np.abs(1.0 - cos))),
            "dtw": float(np.mean(dtw)) * to_m,
            "converged": report.fraction,
            "arrival_s": float(np.max(arrived)) if arrived.size else None,
            "fit_s": float(fit_s[0]), "fit_wall_s": float(fit_s[1]),
            "fit_s_runs": [float(t) for t in fit_s[2]]}


def fit_and_evaluate(demos, starts01: np.ndarray, unit: float,
                     repeats: int = FIT_REPEATS, n_train: int = 4) -> tuple[dict, dict]:
    """Fit every model of :data:`MODELS` on the first ``n_train`` demonstrations
    (``repeats`` times, see :func:`_fit_models`) and evaluate it on the others: ``(models,
    figures per model)`` (see the module docstring; ``unit``: positions are in mm times
    ``unit``)."""
    test = demos[n_train:]
    all_pos = np.concatenate([d.pos for d in demos])
    duration = max(d.t[-1] - d.t[0] for d in demos)
    models = _fit_models(demos[:n_train], repeats)
    return models, {name: _evaluate(models[name][0], models[name][1], test, all_pos, starts01,
                                    duration, unit) for name in MODELS}


def _rel(a: float, b: float) -> float:
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


def run(quick: bool = False, blas_threads: int | None = 1) -> dict:
    """Benchmark figures (JSON-able dict); ``quick``: one shape, fewer random starts."""
    shapes = ["s_curve"] if quick else list(SHAPES)
    n_starts = 20 if quick else 100
    out: dict = {"quick": quick, "n_random_starts": n_starts, "shapes": {}}
    with threadpool_limits(limits=blas_threads, user_api="blas"):
        for shape in shapes:
            per_unit = {}
            starts01 = np.random.default_rng(1).uniform(0.0, 1.0, (n_starts, 2))
            for unit_name, unit in UNITS.items():
                demos = handwriting_demonstrations(shape, np.random.default_rng(0), unit=unit)
                train, test = demos[:4], demos[4:]
                models, per_unit[unit_name] = fit_and_evaluate(
                    demos, starts01, unit, 1 if quick else FIT_REPEATS)
                if unit_name == "m":
                    floor = _regression_floor(train, demos, test)
                    if not quick:
                        floor.update(population_floor(shape, test, unit))
                    per_unit["floor"] = {k: v * 1e-3 / unit if k in _FLOOR_RMSE else v
                                         for k, v in floor.items()}
                    per_unit["dispersion"] = speed_dispersion(demos)
                per_unit[unit_name]["_chosen"] = {
                    "seds_n_components": models["seds"][0].n_components_,
                    "seds_gpmds_n_support": models["seds_gpmds"][0].n_support_,
                    "linear_gpmds_n_support": models["linear_gpmds"][0].n_support_,
                    "seds_gpmds_length_scale": models["seds_gpmds"][0].length_scale_,
                    "seds_gpmds_validation": models["seds_gpmds"][0].validation_.get("chosen"),
                    "linear_gpmds_validation":
                        models["linear_gpmds"][0].validation_.get("chosen"),
                }
            mm, m = per_unit["mm"], per_unit["m"]
            diff = max(_rel(mm[k][f], m[k][f]) for k in MODELS
                       for f in ("velocity_rmse", "direction_error", "dtw", "converged"))
            out["shapes"][shape] = {"m": m, "mm": mm, "mm_vs_m_max_rel_diff": diff,
                                    "regression_floor": per_unit["floor"],
                                    "speed_dispersion": per_unit["dispersion"]}
        out["targets"] = _targets(out["shapes"])
        out["tasks_3d"] = (run_3d(REPORTING_SEEDS_3D[:1], ["around"], n_starts=20) if quick
                           else run_3d())
        out["targets_3d"] = _targets_3d(out["tasks_3d"])
        out["cost"] = learning_cost.run(quick=True if quick else False, blas_threads=blas_threads)
    return out


#: draws of :func:`.reaching_demonstrations` per 3-D task: the defaults were developed on
#: the development draws; the reporting draws were run once, for the figures
DEVELOPMENT_SEEDS_3D = (0, 1, 2)
REPORTING_SEEDS_3D = (9001, 9002)


def run_3d(seeds=REPORTING_SEEDS_3D, tasks=None, n_starts: int = 100,
           repeats: int = 1) -> dict:
    """The learners on the 3-D reaching tasks of :data:`.TASKS_3D`, in metres: per task and
    draw (``seeds``), fit on the first ``n // 2 + 1`` of its 5-9 demonstrations and test on
    the others, the figures of :func:`fit_and_evaluate`, the references ``gpr_train`` and
    ``knn_train`` (:func:`_regression_floor`) and the cuts in SEDS's held-out velocity RMSE
    (``*_velocity_cut``); ``dtw_ratio``: SEDS + GP-MDS's DTW over SEDS's."""
    out = {}
    for task in (TASKS_3D if tasks is None else tasks):
        for seed in seeds:
            demos = reaching_demonstrations(task, np.random.default_rng(seed), unit=1e-3)
            n_train = len(demos) // 2 + 1
            starts01 = np.random.default_rng(1).uniform(0.0, 1.0, (n_starts, 3))
            models, fig = fit_and_evaluate(demos, starts01, 1e-3, repeats, n_train)
            floor = _regression_floor(demos[:n_train], demos, demos[n_train:],
                                      in_sample=False)
            seds = fig["seds"]["velocity_rmse"]
            gp = models["seds_gpmds"][0]
            out[f"{task}[{seed}]"] = {
                **{k: fig[k] for k in MODELS}, "floor": floor, "n_demos": len(demos),
                "seds_gpmds_velocity_cut": 1.0 - fig["seds_gpmds"]["velocity_rmse"] / seds,
                "gpr_train_velocity_cut": 1.0 - floor["gpr_train"] / seds,
                "knn_train_velocity_cut": 1.0 - floor["knn_train"] / seds,
                "dtw_ratio": fig["seds_gpmds"]["dtw"] / fig["seds"]["dtw"],
                "seds_converged_fit": models["seds"][0].converged_,
                "seds_gpmds_chosen": gp.validation_.get("chosen"),
                "seds_gpmds_rejected": gp.validation_.get("rejected", []),
            }
    return out


def _targets_3d(tasks: dict) -> dict:
    """The 3-D set's targets, per task and draw and overall: SEDS + GP-MDS cuts SEDS's
    held-out velocity RMSE by 15 %, its DTW is within 1.1 times SEDS's, it converges from at
    least as many random starts as SEDS (Euler at 60 Hz, 30,000 steps), and where a
    reference (k-NN average, GP regression) cuts SEDS's error by 20 % or more, it gets 60 %
    of the larger of those cuts."""
    res = {}
    for key, r in tasks.items():
        ref = max(r["knn_train_velocity_cut"], r["gpr_train_velocity_cut"])
        res[key] = {
            "velocity_cut_ge_15pct": r["seds_gpmds_velocity_cut"] >= 0.15,
            "dtw_within_1_1": r["dtw_ratio"] <= 1.1,
            "converges_like_seds": r["seds_gpmds"]["converged"] >= r["seds"]["converged"],
            "reference_cut_60pct": ref < 0.2 or r["seds_gpmds_velocity_cut"] >= 0.6 * ref,
        }
    keys = next(iter(res.values())).keys() if res else []
    res["all"] = {k: all(v[k] for v in res.values()) for k in keys}
    return res


def _targets(shapes: dict) -> dict:
    """The benchmark's targets, per shape and overall: SEDS + GP-MDS cuts SEDS's held-out
    velocity error by 30 %, its DTW is not worse, every random start converges, mm and m
    agree within 1 % and every fit takes under 2 s."""
    res = {}
    for shape, r in shapes.items():
        m = r["m"]
        cut = 1.0 - m["seds_gpmds"]["velocity_rmse"] / m["seds"]["velocity_rmse"]
        floor = r["regression_floor"]
        res[shape] = {
            "seds_gpmds_velocity_cut": cut,
            # the cut plain GP regression gets (from the training demonstrations / in-sample
            # on all of them): what any learner could reach on this data
            "gpr_train_velocity_cut": 1.0 - floor["gpr_train"] / m["seds"]["velocity_rmse"],
            "gpr_all_velocity_cut": 1.0 - floor["gpr_all"] / m["seds"]["velocity_rmse"],
            # the local average of the same training demonstrations (not a stable DS)
            "knn_train_velocity_cut": 1.0 - floor["knn_train"] / m["seds"]["velocity_rmse"],
            # the most any first-order field could cut (E[xdot | x] from 700 demonstrations)
            **({"population_velocity_cut":
                1.0 - floor["population"] / m["seds"]["velocity_rmse"]}
               if "population" in floor else {}),
            "velocity_cut_ge_30pct": cut >= 0.3,
            "dtw_not_worse": m["seds_gpmds"]["dtw"] <= m["seds"]["dtw"] * (1 + 1e-9),
            "all_converge": all(m[k]["converged"] == 1.0 for k in MODELS),
            "mm_m_within_1pct": r["mm_vs_m_max_rel_diff"] <= 0.01,
            "fit_under_2s": all(r[u][k]["fit_s"] < 2.0 for u in UNITS for k in MODELS),
        }
    keys = [k for k in next(iter(res.values())) if not k.endswith("_velocity_cut")]
    res["all"] = {k: all(v[k] for v in res.values()) for k in keys}
    return res
