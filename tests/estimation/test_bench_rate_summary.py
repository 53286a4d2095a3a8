"""The physics-rate benchmark's summary: per-seed differences from the reference setting."""

from emds_lab.bench.rate import summarise


def test_summary_compares_each_setting_with_the_reference_per_seed():
    def trial(te, tr, grasped=True):
        return {"time_to_estimate": te, "time_to_reach": tr, "grasped": grasped, "wall_s": 1.0}

    rows = {
        "ref": {("cylinder", 0): trial(3.0, 4.0), ("cylinder", 1): trial(5.0, 6.0)},
        "fast": {("cylinder", 0): trial(3.0, 4.05), ("cylinder", 1): trial(None, None, False)},
    }
    out = summarise(rows, ("cylinder",), 2, reference="ref")["results"]
    assert "time_to_reach_diff_median" not in out["ref"]
    fast = out["fast"]
    assert fast["time_to_reach_success"] == 0.5 and fast["grasped"] == 0.5
    assert abs(fast["time_to_reach_diff_median"] - 0.05) < 1e-9
    assert fast["time_to_estimate_same_within_0.1s"] == 1.0
