"""The learning tasks through the CLI: fit, save, reload into a rollout, replay --check."""

import json

import pytest

from emds_lab.learning import load_model


@pytest.mark.slow
def test_learn_chain_od_gpmds_hs_then_rollout(cli, tmp_path):
    runs = {}
    for task, extra in [
        ("learn_od", []),
        ("learn_gpmds", [f"task.learn.od_artifact={tmp_path / 'learn_od' / 'od.json'}"]),
        ("learn_hs", []),
    ]:
        run_dir = tmp_path / task
        proc = cli("emds_lab.cli", f"task={task}", f"hydra.run.dir={run_dir}", *extra)
        assert proc.returncode == 0, proc.stderr[-3000:]
        runs[task] = json.loads((run_dir / "metrics.json").read_text())
        assert (run_dir / "run.mcap").stat().st_size > 0
        assert list(run_dir.glob("*.png"))
    assert runs["learn_od"]["test_velocity_error"] < 0.1
    assert runs["learn_od"]["test_final_distance_max"] < 0.1
    gp = runs["learn_gpmds"]
    # On this accurate SEDS the map is kept only if it beats the OD on held-out demos.
    assert gp["length_scale_fitted"] > 0 and gp["validation_od_velocity_error"] > 0
    assert gp["train_velocity_error"] <= gp["od_train_velocity_error"] + 1e-12
    assert (gp["n_support"] > 0) == (gp["validation_chosen"] != "od")
    scale = gp["validation_output_scale"]
    assert (scale is None) if gp["validation_chosen"] == "od" else (0.0 < scale <= 1.0)
    assert runs["learn_hs"]["train_rmse"] < 0.1
    hs = load_model(tmp_path / "learn_hs" / "hs.json")
    assert hs(0.05) > 0.8 and hs(0.9) < 0.2  # the teacher's falling step

    rollout = tmp_path / "rollout"
    proc = cli(
        "emds_lab.cli",
        "task=rollout",
        f"hydra.run.dir={rollout}",
        "od=learned",
        f"od.path={tmp_path / 'learn_od' / 'od.json'}",
        "modulation=gp_mds",
        f"modulation.path={tmp_path / 'learn_gpmds' / 'gp_mds.json'}",
        "hs_model=learned",
        f"hs_model.path={tmp_path / 'learn_hs' / 'hs.json'}",
        "signal=ramp",
        "task.duration=6",
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads((rollout / "metrics.json").read_text())["converged"]

    proc = cli("emds_lab.cli.replay", str(tmp_path / "learn_od"), "--check", "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["check"]["max_abs_diff"] == 0.0


def test_missing_artifact_path_is_a_clear_error(cli, tmp_path):
    proc = cli("emds_lab.cli", "task=learn_gpmds", f"hydra.run.dir={tmp_path}")
    assert proc.returncode != 0
    assert "od_artifact" in proc.stderr
