"""The sweep and study benchmarks: the figures of a two-trial sweep count the trials it ran
and relate its wall time to theirs; the study extrapolates its sweep to 300 trials."""

import pytest


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    from emds_lab.bench.sweep import _one

    overrides = ["task=fig1a", "seed=0,1", "task.plot=false", "task.duration=0.5"]
    return _one(overrides, 1, "emds", tmp_path_factory.mktemp("sweep"))


def test_a_sweep_reports_its_trials_and_overhead(small_sweep):
    out = small_sweep
    assert (out["n_trials"], out["failed"], out["n_workers"]) == (2, 0, 1)
    assert out["sum_trial_wall_s"] > 0
    assert out["ideal_wall_s"] == pytest.approx(out["sum_trial_wall_s"], abs=0.001)
    assert out["overhead_ratio"] == pytest.approx(out["sweep_wall_s"] / out["ideal_wall_s"],
                                                  rel=0.01)
    # launch to the first trial's end (clocks read a few ms apart from the sweep's wall time)
    assert 0 < out["first_trial_end_s"] <= out["sweep_wall_s"] + 0.05
    assert out["resume_wall_s"] > 0


def test_the_study_extrapolates_to_300_trials(monkeypatch):
    from emds_lab.bench import study

    figures = {"n_trials": 6, "sweep_wall_s": 12.0}
    monkeypatch.setattr(study, "_one", lambda overrides, n_jobs, machinery, tmp: dict(figures))
    out = study._study(["experiment=exp1", "seed=range(1)"], None)
    assert out["study_300_wall_s_extrapolated"] == 600.0
    assert out["overrides"] == "experiment=exp1 seed=range(1)"
