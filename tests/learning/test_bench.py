import json

from emds_lab.bench.learning_cost import run


def test_quick_benchmark_reports_json_figures(capsys):
    out = run(quick=True)
    assert capsys.readouterr().out == ""  # prints nothing
    json.dumps(out)
    for key in ("seds_fit_s", "seds_query_us", "seds_batch_s", "gpmds_100_fit_s",
                "gpmds_300_query_us", "gpmds_300_batch_s"):
        assert out[key] > 0
    assert out["gpmds_100_support"] == 100 and out["gpmds_300_support"] == 300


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
