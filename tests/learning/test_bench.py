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
    # the 3-D set (one task and draw with quick): the same figures, the Euler check at 60 Hz
    (task, row), = out["tasks_3d"].items()
    assert task == "around[9001]" and 5 <= row["n_demos"] <= 9
    assert row["seds"]["converged"] == 1.0 and 0.0 < row["seds_converged_fit"] <= 1.0
    assert row["seds_gpmds"]["velocity_rmse"] <= row["seds"]["velocity_rmse"]
    assert set(out["targets_3d"]["all"]) == {"velocity_cut_ge_15pct", "dtw_within_1_1",
                                             "converges_like_seds", "reference_cut_60pct"}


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


def test_the_cut_factor_is_the_same_computed_directly_or_by_the_tree():
    """GP-MDS's cut factor ``a(x)``: distances computed directly for small batches (a KD-tree
    query costs more there) equal the tree's to the last bit, on either side of the size
    where the two paths meet, and at a cut point itself (distance 0: the floor)."""
    import numpy as np
    from scipy.spatial import cKDTree

    from emds_lab.learning import GPMDS, StableLinearDS
    from emds_lab.learning.gpmds.zeros import _CUT_DIRECT

    rng = np.random.default_rng(5)
    model = GPMDS(StableLinearDS())
    C = rng.normal(scale=0.05, size=(40, 2))
    model.n_features_in_ = 2
    model._set_cut(C, 0.2, 0.01)
    tree = cKDTree(C)
    for n in (1, _CUT_DIRECT // len(C), _CUT_DIRECT // len(C) + 1, 300):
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
