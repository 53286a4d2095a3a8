import json

import pytest

from emds_lab.bench.learning_cost import run


def test_quick_benchmark_reports_json_figures(capsys):
    out = run(quick=True)
    assert capsys.readouterr().out == ""  # prints nothing
    json.dumps(out)
    for key in ("seds_fit_s", "seds_query_us", "seds_batch_s", "gpmds_100_fit_s",
                "gpmds_300_query_us", "gpmds_300_batch_s"):
        assert out[key] > 0
    assert out["gpmds_100_support"] == 100 and out["gpmds_300_support"] == 300


@pytest.mark.bench
def test_handwriting_benchmark_quick_is_unit_invariant_json(monkeypatch):
    import emds_lab.bench.learning as bench

    monkeypatch.setattr(bench.learning_cost, "run", lambda **_: {})
    out = bench.run(quick=True)
    json.dumps(out, allow_nan=False)
    shape = out["shapes"]["s_curve"]
    assert shape["mm_vs_m_max_rel_diff"] <= 0.01
    for model in bench.MODELS:
        row = shape["m"][model]
        assert row["converged"] == 1.0 and row["velocity_rmse"] > 0 and row["fit_s"] > 0
    # the regression floor: plain GP regression in-sample on all 7 demonstrations beats
    # the one fitted on the 4 training ones, and both beat the stable linear fit
    floor = shape["regression_floor"]
    assert 0 < floor["gpr_all"] < floor["gpr_train"] < shape["m"]["linear"]["velocity_rmse"]
    assert out["targets"]["s_curve"]["gpr_all_velocity_cut"] > 0
    # GP-MDS never worse than its OD on the held-out demonstrations of this shape
    assert shape["m"]["seds_gpmds"]["velocity_rmse"] <= shape["m"]["seds"]["velocity_rmse"]
    assert shape["m"]["linear_gpmds"]["velocity_rmse"] <= shape["m"]["linear"]["velocity_rmse"]


@pytest.mark.bench
def test_population_floor_is_below_every_learner_on_the_s_curve():
    """The population floor (E[xdot | x] under the generator, from 700 fresh
    demonstrations) is an estimate of what no first-order field can beat: it is below the
    held-out error of plain GP regression from the 4 training demonstrations and of every
    learner, and above 0 (the time warping puts several speeds at one place). Measured in mm:
    floor 23.0, GP regression 26.8, SEDS 31.2, SEDS + GP-MDS 26.3 mm/s."""
    import numpy as np

    import emds_lab.bench.learning as bench
    from emds_lab.learning.synthetic import handwriting_demonstrations

    demos = handwriting_demonstrations("s_curve", np.random.default_rng(0))
    floor = bench.population_floor("s_curve", demos[4:])
    assert floor["population_k"] in bench._K_GRID and floor["population_n_demos"] == 700
    gpr = bench._regression_floor(demos[:4], demos, demos[4:])["gpr_train"]
    starts01 = np.random.default_rng(1).uniform(0.0, 1.0, (4, 2))
    _, figures = bench.fit_and_evaluate(demos, starts01, 1.0, repeats=1)
    learners = {k: v["velocity_rmse"] * 1e3 for k, v in figures.items()}  # m/s -> mm/s
    assert 0.0 < floor["population"] < gpr, (floor, gpr)
    assert all(floor["population"] < e for e in learners.values()), (floor, learners)


def test_the_population_bound_weighs_neighbours_as_scikit_learn_does():
    """The bound's k is chosen from one neighbour query at the largest k: the first k of
    those neighbours, weighted by ``_distance_weighted``, give scikit-learn's
    ``KNeighborsRegressor(k, weights="distance").predict`` to the last bit, also for a query
    on a training point (which then takes that point's value)."""
    import numpy as np
    from sklearn.neighbors import KNeighborsRegressor

    import emds_lab.bench.learning as bench

    rng = np.random.default_rng(4)
    X, V = rng.normal(size=(500, 2)), rng.normal(size=(500, 2))
    Q = np.vstack([X[:3], rng.normal(size=(200, 2))])  # 3 queries on training points
    dist, ind = KNeighborsRegressor(64).fit(X, V).kneighbors(Q)
    for k in (1, 5, 20, 64):
        expected = KNeighborsRegressor(k, weights="distance").fit(X, V).predict(Q)
        got = bench._distance_weighted(np.ascontiguousarray(dist[:, :k]), ind[:, :k], V)
        assert np.array_equal(got, expected), k
    assert np.array_equal(got[:3], V[:3])


@pytest.mark.bench
def test_fit_times_are_the_least_of_repeated_fits():
    """Each model is fitted ``repeats`` times to the same model; ``fit_s`` is the least CPU
    time, and a GP-MDS run includes its own OD's fit, run by run."""
    import numpy as np

    import emds_lab.bench.learning as bench
    from emds_lab.learning.synthetic import handwriting_demonstrations

    demos = handwriting_demonstrations("corners", np.random.default_rng(201), unit=1e-3)
    models = bench._fit_models(demos[:4], repeats=2)
    assert set(models) == set(bench.MODELS)
    for name, (_, (cpu, wall, runs)) in models.items():
        assert len(runs) == 2 and cpu == min(runs) and wall > 0.0, name
    for od in ("linear", "seds"):
        assert all(g > o for g, o in zip(models[f"{od}_gpmds"][1][2], models[od][1][2]))


def test_learning_draws_quick_repeats_the_protocol_on_a_fresh_draw():
    """One fresh draw of the S-curve (seed 100, never used in development): the same
    protocol as the benchmark, its figures consistent with its summary; GP-MDS never worse
    than SEDS on the held-out demonstrations and every random start converging."""
    from emds_lab.bench import learning_draws

    out = learning_draws.run(quick=True)
    json.dumps(out, allow_nan=False)
    (draw,) = out["draws"]["s_curve"]
    assert draw["seed"] == 100 and out["seeds"] == [100, 110]
    models = draw["models"]
    cut = 1.0 - models["seds_gpmds"]["velocity_rmse"] / models["seds"]["velocity_rmse"]
    assert draw["seds_gpmds_velocity_cut"] == cut >= 0.0
    assert draw["all_converge"] and draw["dtw_not_worse"]
    # the bound is a bound: no learner below E[xdot | x]
    assert all(draw["floor"]["population"] < m["velocity_rmse"] for m in models.values())
    summary = out["summary"]["s_curve"]
    assert summary["n_draws"] == 1
    assert summary["seds_gpmds_velocity_cut"]["median"] == cut
    assert summary["velocity_cut_ge_30pct"] == int(cut >= 0.3)


@pytest.mark.bench
def test_knn_floor_chooses_k_on_the_training_demonstrations_only():
    """The local-average reference: k comes from leave-one-demonstration-out on the 4
    training demonstrations (the same k whatever the test set), its error is the plain
    k-nearest-neighbour average's, and it is above the E[xdot | x] bound."""
    import numpy as np
    from sklearn.neighbors import KNeighborsRegressor

    import emds_lab.bench.learning as bench
    from emds_lab.learning.demonstrations import stack_demonstrations
    from emds_lab.learning.synthetic import handwriting_demonstrations

    demos = handwriting_demonstrations("s_curve", np.random.default_rng(0))
    err, k = bench.knn_floor(demos[:4], demos[4:])
    assert k in bench._KNN_GRID
    assert bench.knn_floor(demos[:4], demos[5:])[1] == k  # the test set does not choose k
    X, V, _ = stack_demonstrations(demos[:4])
    Xt, Vt, _ = stack_demonstrations(demos[4:])
    P = KNeighborsRegressor(k).fit(X, V).predict(Xt)
    assert err == np.sqrt(np.mean(np.sum((P - Vt) ** 2, axis=1)))
    assert bench.population_floor("s_curve", demos[4:])["population"] < err


def test_gp_benchmark_compares_the_same_means_and_restores_predict():
    """``emds-lab-bench gp`` times the previous kernel formula against the current one: the
    two must give the same means, and the swap must not outlive its block."""
    import numpy as np

    from emds_lab.bench import gp as bench
    from emds_lab.learning.gp import IncrementalGP

    current = IncrementalGP.predict
    out = bench.run(quick=True)
    json.dumps(out)
    assert IncrementalGP.predict is current
    for fig in out["predict"].values():
        assert fig["now_us"] > 0 and fig["previous_us"] > 0
        assert fig["max_rel_diff"] < 1e-12
    rng = np.random.default_rng(3)
    gp = IncrementalGP.from_points(rng.uniform(-1, 1, (30, 2)), rng.normal(size=(30, 2)),
                                   0.2, 1.3, 0.1)
    P = rng.uniform(-1.5, 1.5, (40, 2))
    mean, std = gp.predict(P, return_std=True)
    with bench.previous_predict():
        assert IncrementalGP.predict is not current
        before, before_std = gp.predict(P, return_std=True)
    np.testing.assert_allclose(mean, before, rtol=0, atol=1e-12 * np.abs(before).max())
    np.testing.assert_allclose(std, before_std, rtol=0, atol=1e-12)
    # the cut's distances: computed directly for small batches, the KD-tree's bits
    from emds_lab.learning import gpmds

    assert out["cut"]["n_cut_points"] > 0 and out["cut"]["same_bits"] is True
    assert set(out["cut"]) >= {"query_1", "query_20", "query_120"}
    direct = gpmds.GPMDS._cut_factor
    with bench.tree_cut_distances():
        assert gpmds.GPMDS._cut_factor is bench._previous_cut_factor
    assert gpmds.GPMDS._cut_factor is direct


def test_the_cut_factor_is_the_same_computed_directly_or_by_the_tree():
    """GP-MDS's cut factor ``a(x)``: distances computed directly for small batches (a KD-tree
    query costs more there) equal the tree's to the last bit, on either side of the size
    where the two paths meet, and at a cut point itself (distance 0: the floor)."""
    import numpy as np
    from scipy.spatial import cKDTree

    from emds_lab.learning import GPMDS, StableLinearDS, gpmds

    rng = np.random.default_rng(5)
    model = GPMDS(StableLinearDS())
    C = rng.normal(scale=0.05, size=(40, 2))
    model.n_features_in_ = 2
    model._set_cut(C, 0.2, 0.01)
    tree = cKDTree(C)
    for n in (1, gpmds._CUT_DIRECT // len(C), gpmds._CUT_DIRECT // len(C) + 1, 300):
        Q = rng.normal(scale=0.08, size=(n, 2))
        Q[0] = C[7]
        d, _ = tree.query(Q)
        expected = 1.0 - (1.0 - 0.2) * np.exp(-0.5 * (d / 0.01) ** 2)
        got = model._cut_factor(Q)
        assert np.array_equal(got, expected), n
        assert got[0] == 1.0 - (1.0 - 0.2)  # at a cut point: the floor
        # rows the tree refuses give the same factor in a large batch as alone: NaN for a
        # NaN coordinate, 1 (far from every cut point) for an infinite one
        Q[1:4] = [[np.nan, 0.0], [np.inf, 0.0], [-np.inf, np.nan]] if n >= 4 else Q[1:4]
        got = model._cut_factor(Q)
        alone = np.concatenate([model._cut_factor(q[None]) for q in Q])
        assert np.array_equal(got, alone, equal_nan=True), n
        if n >= 4:
            assert np.isnan(got[1]) and got[2] == 1.0 and np.isnan(got[3])
            assert np.array_equal(got[4:], expected[4:])


def test_learning_spread_quick_measures_the_random_state_and_the_grid_in_hindsight():
    """``learning_spread`` on the S-curve's first development draw, random states 0 and 1:
    state 0 is the default SEDS, the hindsight build of the kept candidate reproduces the
    kept map's held-out error (it is kept at full strength, uncut, on this draw), so the
    best candidate's cut is at least the chosen one's, and the summary is that of the
    draws."""
    import numpy as np

    from emds_lab.bench import learning_spread
    from emds_lab.bench.learning import _rmse
    from emds_lab.learning import SEDS, stack_demonstrations
    from emds_lab.learning.synthetic import handwriting_demonstrations

    out = learning_spread.run(quick=True)
    json.dumps(out, allow_nan=False)
    assert out["seeds"] == [200, 201] and out["random_states"] == [0, 1]
    (draw,) = out["draws"]["s_curve"]
    demos = handwriting_demonstrations("s_curve", np.random.default_rng(200), unit=1e-3)
    X, V, g = stack_demonstrations(demos[:4])
    Xt, Vt, _ = stack_demonstrations(demos[4:])
    state0 = draw["states"][0]
    assert state0["seds_velocity_rmse"] == _rmse(SEDS().fit(X, V, g).predict(Xt), Vt)
    grid = draw["grid"]
    kept = grid["candidates"][grid["chosen"]]["velocity_rmse"]
    assert abs(1.0 - kept / state0["seds_velocity_rmse"] - grid["chosen_velocity_cut"]) < 1e-12
    assert grid["best_velocity_cut"] >= grid["chosen_velocity_cut"]
    assert grid["best_velocity_cut"] == 1.0 - min(
        c["velocity_rmse"] for c in grid["candidates"]) / state0["seds_velocity_rmse"]
    summary = out["summary"]["s_curve"]
    errs = [s["seds_velocity_rmse"] for s in draw["states"]]
    assert summary["seds_rmse_max_over_min"]["max"] == max(errs) / min(errs)
    assert summary["n_fits"] == 2 and summary["fits_with_cut_ge_30pct"] == sum(
        s["velocity_cut"] >= 0.3 for s in draw["states"])
    assert summary["grid"]["chosen_velocity_cut_median"] == grid["chosen_velocity_cut"]
    # the mean field of the two SEDS fits, and its error against theirs
    fields = [SEDS(random_state=r).fit(X, V, g).predict(Xt) for r in (0, 1)]
    assert draw["seds_mean_field_velocity_rmse"] == _rmse(np.mean(fields, axis=0), Vt)
    assert summary["seds_mean_field_over_mean_rmse"]["max"] == (
        draw["seds_mean_field_velocity_rmse"] / np.mean(errs))


def test_the_residual_reference_is_gp_regression_of_what_the_od_leaves():
    """``residual_regression``: with an OD that predicts 0 it is plain GP regression of the
    velocity (``gpr_train``, to the last bit); with SEDS it is SEDS plus the regression of
    SEDS's residual, so it changes with the OD."""
    import numpy as np

    import emds_lab.bench.learning as bench
    from emds_lab.learning import SEDS, stack_demonstrations
    from emds_lab.learning.synthetic import handwriting_demonstrations

    class Zero:
        def predict(self, X):
            return np.zeros_like(X)

    demos = handwriting_demonstrations("corners", np.random.default_rng(0), unit=1e-3)
    train, test = demos[:4], demos[4:]
    floor = bench._regression_floor(train, demos, test, in_sample=False)
    assert bench.residual_regression(Zero(), train, test) == floor["gpr_train"]
    X, V, g = stack_demonstrations(train)
    seds = SEDS().fit(X, V, g)
    Xt, Vt, _ = stack_demonstrations(test)
    with_seds = bench.residual_regression(seds, train, test)
    assert with_seds != floor["gpr_train"]
    assert with_seds < bench._rmse(seds.predict(Xt), Vt)  # the residual is learnable here


def test_learning_bound_quick_estimates_the_bound_and_the_references():
    """``learning_bound --quick``: the S-curve's bound from 70 and 140 demonstrations and the
    references on the benchmark's draw (seed 0, in m); every cut is that of its error in
    SEDS's, SEDS's error is the learning benchmark's, and the references' errors are those
    of :mod:`emds_lab.bench.learning`'s functions."""
    import numpy as np

    import emds_lab.bench.learning as bench
    from emds_lab.bench import learning_bound
    from emds_lab.learning import SEDS, stack_demonstrations
    from emds_lab.learning.synthetic import handwriting_demonstrations

    out = learning_bound.run(quick=True)
    json.dumps(out, allow_nan=False)
    shape = out["shapes"]["s_curve"]
    demos = handwriting_demonstrations("s_curve", np.random.default_rng(0), unit=1e-3)
    X, V, g = stack_demonstrations(demos[:4])
    Xt, Vt, _ = stack_demonstrations(demos[4:])
    seds_rmse = bench._rmse(SEDS().fit(X, V, g).predict(Xt), Vt)
    assert [p["n_demos"] for p in shape["population"]] == [70, 140]
    for p in shape["population"]:
        assert p["k"] in out["k_grid"] and p["k_at_grid_top"] == (p["k"] == max(out["k_grid"]))
        assert p["velocity_cut"] == 1.0 - p["velocity_rmse"] / seds_rmse
        assert 0.0 < p["validation_rmse"] and 0.0 < p["velocity_rmse"] < seds_rmse
    draw = shape["benchmark_draw"]
    rmse = draw["velocity_rmse"]
    assert draw["seed"] == 0 and rmse["seds"] == seds_rmse
    floor = bench._regression_floor(demos[:4], demos, demos[4:], in_sample=False)
    assert rmse["gpr_train"] == floor["gpr_train"] and rmse["knn_train"] == floor["knn_train"]
    for k in learning_bound.REFERENCES:
        assert draw[f"{k}_velocity_cut"] == 1.0 - rmse[k] / seds_rmse
    assert shape["draws"] == [] and shape["summary"] is None
    summary = learning_bound.summarise([draw, draw])
    assert summary["n_draws"] == 2 and summary["seds_residual"]["median"] == (
        draw["seds_residual_velocity_cut"])
    assert summary["knn_train"]["draws_ge_30pct"] == 2 * (draw["knn_train_velocity_cut"] >= 0.3)
