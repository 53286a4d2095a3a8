"""The early-stop benchmark's summary: what ending a trial after the grasp changes."""

from emds_lab.bench.stop import summarise


def _row(setting, condition, seed, te, tr, grasped=True):
    return {"setting": setting, "object": "drill", "condition": condition, "seed": seed,
            "wall_s": 1.0, "time_to_estimate": te, "time_to_reach": tr,
            "estimated_at_start": False, "grasped": grasped, "failure": None, "duration": 30.0}


def test_summary_finds_the_trials_an_early_end_changes():
    rows = [
        # seed 0: the same either way
        _row("full", "emds", 0, 3.0, 5.0), _row("early", "emds", 0, 3.0, 5.0),
        _row("full", "lmds", 0, 6.0, 8.0), _row("early", "lmds", 0, 6.0, 8.0),
        # seed 1: LMDS reaches at 14 s only when the trial runs on
        _row("full", "emds", 1, 4.0, 6.0), _row("early", "emds", 1, 4.0, 6.0),
        _row("full", "lmds", 1, 7.0, 14.0), _row("early", "lmds", 1, 7.0, None),
    ]
    out = summarise(rows)["drill"]
    lmds = out["changes"]["lmds"]
    assert lmds["n_pairs"] == 2 and lmds["time_to_reach_differs"] == [1]
    assert lmds["reached_only_when_full"] == [1] and lmds["time_to_estimate_differs"] == []
    assert out["changes"]["emds"]["time_to_reach_differs"] == []
    # arrivals only: early 5.5 / 8 (the slow trial dropped), full 5.5 / 11
    assert out["early"]["time_to_reach_mean_ratio"] == round(5.5 / 8.0, 3)
    assert out["full"]["time_to_reach_mean_ratio"] == 0.5
    # restricted: the early trial that never reached counts 30 s
    assert out["early"]["lmds"]["time_to_reach_restricted_mean"] == 19.0
    assert out["full"]["time_to_reach_restricted_mean_ratio"] == 0.5
