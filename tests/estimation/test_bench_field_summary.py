"""The field-vs-live benchmark's summary: successes per model, paired differences, seeds."""

from emds_lab.bench.field import summarise


def _trial(model, seed, te, tr, grasped=True, corr=0.95):
    return {"object": "drill", "seed": seed, "measurement": model, "time_to_estimate": te,
            "time_to_reach": tr, "grasped": grasped, "failure": None, "wall_s": 2.0,
            "corr_median": corr, "verdicts_agree": 0.98, "distance_diff_median_m": 3e-4,
            "same_best": 0.5}


def test_summary_pairs_seeds_and_names_the_ones_whose_outcome_differs():
    trials = [_trial("live", 0, 3.0, 5.0), _trial("field", 0, 3.2, 5.1),
              _trial("live", 1, 4.0, None, False), _trial("field", 1, 4.0, 7.0),
              _trial("live", 2, None, None, False, None), _trial("field", 2, None, None, False)]
    out = summarise(trials)["drill"]
    assert out["n"] == 3 and out["seeds"] == [0, 2]
    assert out["live_time_to_estimate_success"] == 2 and out["field_time_to_reach_success"] == 2
    assert out["live_grasped"] == 1 and out["field_grasped"] == 2
    assert abs(out["time_to_estimate_abs_diff_max"] - 0.2) < 1e-9  # seeds 0 and 1 paired
    assert abs(out["time_to_reach_diff_median"] - 0.1) < 1e-9  # only seed 0 has both
    assert out["seeds_with_different_outcome"] == [1]
    assert out["likelihood_corr_median"] == 0.95  # the None of seed 2 is left out
