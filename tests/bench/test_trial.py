"""The trial benchmark's figures of one short trial: the split adds up to the wall time,
the plant ran the trial's duration, and logging off writes no log."""

import json

import pytest


@pytest.fixture(scope="module")
def trials():
    from emds_lab.bench.trial import one_trial

    return {"log": one_trial(["task.duration=0.5"]),
            "no_log": one_trial(["task.duration=0.5"], log=False)}


def test_one_trial_splits_its_wall_time(trials):
    for got in trials.values():
        json.dumps(got, allow_nan=False)
        assert got["plant_s"] == pytest.approx(0.5, abs=0.02)
        assert got["real_time_factor"] == pytest.approx(got["plant_s"] / got["wall_s"], rel=0.02,
                                                      abs=0.006)  # rounded to 0.01
        parts = got["physics_s"] + got["filter_s"] + got["logging_s"] + got["other_s"]
        assert parts == pytest.approx(got["wall_s"], abs=0.005)
        assert got["physics_s"] > 0 and got["filter_s"] > 0
        cpu = (got["physics_cpu_s"] + got["filter_cpu_s"] + got["logging_cpu_s"]
               + got["other_cpu_s"])
        assert cpu == pytest.approx(got["main_thread_cpu_s"], abs=0.005)
    assert trials["log"]["mcap_kb"] > 0 and trials["log"]["logging_s"] > 0
    assert trials["no_log"]["mcap_kb"] == 0 and trials["no_log"]["logging_s"] == 0


def test_medians_keep_every_figure(trials):
    from emds_lab.bench.trial import _median

    a, b = trials["log"], trials["no_log"]
    got = _median([a, b, a])
    assert got.keys() == a.keys()
    assert got["wall_s"] == round(a["wall_s"], 3)


def test_filter_and_physics_compares_each_variant_with_the_default(monkeypatch):
    from emds_lab.bench import trial

    monkeypatch.setattr(trial, "VARIANTS", {"default": [], "400hz": ["plant.world.dt=0.0025"]})
    out = trial.filter_and_physics(["task.duration=0.3"], repeats=1)
    assert set(out["default"]) == set(out["400hz"])
    assert out["ratio_wall_400hz"] == pytest.approx(
        out["400hz"]["wall_s"] / out["default"]["wall_s"], abs=0.001)
    assert not [k for k in out if k.endswith("_default")]
