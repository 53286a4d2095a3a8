"""The quick benchmarks' figures hold their invariants: positive times, rates that are the
inverse of the times they come from, JSON-serialisable, and nothing printed."""

import json

import pytest


def _positive(figures: dict, keys) -> None:
    for key in keys:
        assert figures[key] > 0, key


def test_ds_quick(capsys):
    from emds_lab.bench import ds

    out = ds.run(quick=True)
    assert capsys.readouterr().out == ""
    json.dumps(out, allow_nan=False)
    assert out["batch_points"] == 10**4
    for dim in ("d2", "d3"):
        fig = out[dim]
        _positive(fig, ("velocity_single_us", "velocity_at_h_single_us", "velocity_batch_s"))
        assert fig["batch_points_per_s"] == pytest.approx(10**4 / fig["velocity_batch_s"])
    assert out["exp1_approach"]["velocity_at_h_single_us"] > 0


def test_time_per_call_counts_one_warm_up_and_the_timed_calls():
    from emds_lab.bench.ds import time_per_call

    calls = []
    ticks = iter([10.0, 16.0])
    assert time_per_call(lambda: calls.append(1), 3, clock=lambda: next(ticks)) == 2.0
    assert len(calls) == 4


def test_log_quick_writes_and_reads_back_every_message(capsys):
    from emds_lab.bench import log

    out = log.run(quick=True)
    assert capsys.readouterr().out == ""
    json.dumps(out, allow_nan=False)
    assert (out["n_messages"], out["repeats"]) == (2000, 1)
    for kind in ("loop_state", "frame_transforms"):
        _positive(out, (f"{kind}_write_msgs_per_s", f"{kind}_read_msgs_per_s"))
    # 8 frames per FrameTransforms message: more bytes than one LoopState
    assert out["frame_transforms_bytes_per_msg"] > out["loop_state_bytes_per_msg"] > 0


def test_sim_quick(capsys):
    from emds_lab.bench import sim

    out = sim.run(quick=True)
    assert capsys.readouterr().out == ""
    json.dumps(out, allow_nan=False)
    assert out["sim_seconds"] == 3.0
    for case, dt in (("hand", 0.001), ("probe", 0.001), ("hand_dt_2ms", 0.002)):
        fig = out[case]
        assert fig["physics_dt"] == dt
        _positive(fig, ("physics_steps_per_s", "us_per_physics_step", "us_stepSimulation",
                        "real_time_factor", "wall_s_per_30s_trial"))
        # PyBullet's own step is part of the plant's step
        assert fig["us_stepSimulation"] <= fig["us_per_physics_step"]
        assert 0.0 <= fig["contact_fraction"] <= 1.0
    assert out["hand"]["contact_fraction"] > 0  # the circle passes over the object


def test_pf_quick_on_one_object(monkeypatch, capsys):
    from emds_lab.bench import pf

    monkeypatch.setattr(pf, "OBJECTS", ("cylinder",))
    out = pf.run(quick=True)
    assert capsys.readouterr().out == ""
    json.dumps(out, allow_nan=False)
    assert set(out) == {"target_evals_per_s", "cylinder"}
    fig = out["cylinder"]
    for situation in ("far", "near", "converged"):
        for model in ("live", "field"):
            assert fig[f"evals_per_s_{situation}_300_{model}"] > 0
        ratio = (fig[f"evals_per_s_{situation}_300_field"]
                 / fig[f"evals_per_s_{situation}_300_live"])
        assert fig[f"speedup_{situation}_300"] == pytest.approx(ratio, abs=0.006)
    agree = [v for k, v in fig.items() if k.startswith("agree_")]
    assert agree and all(0.0 <= v <= 1.0 for v in agree)
