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
