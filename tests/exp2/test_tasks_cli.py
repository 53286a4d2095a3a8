"""Exp. 2 tasks end to end through the CLI (short runs), the MCAP content, the teaching runs."""

import json

import numpy as np
import pytest

from emds_lab.learning import load_activation_samples
from emds_lab.log import read_run


def run(cli, run_dir, *overrides):
    proc = cli("emds_lab.cli", f"hydra.run.dir={run_dir}", *overrides)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads((run_dir / "metrics.json").read_text())


@pytest.fixture(scope="module")
def avoid(tmp_path_factory):
    from tests.conftest import run_cli

    tmp = tmp_path_factory.mktemp("exp2a")
    # seed 0's layout: the cylinder is hit at about 1 s; 8 s is enough to see the climb
    common = ["task=avoid_over", "task.duration=8", "seed=0"]
    return {c: (tmp / c, run(run_cli, tmp / c, *common, f"condition={c}"))
            for c in ("emds", "ignore")}


def test_avoid_over_emds_climbs_and_ignore_pushes(avoid):
    (d_e, m_e), (d_i, m_i) = avoid["emds"], avoid["ignore"]
    assert m_e["n_collisions"] >= 1 and m_i["n_collisions"] >= 1
    assert m_i["displacement"] > 0.02  # h = 0 pushes the cylinder along
    assert m_e["displacement"] < 0.5 * m_i["displacement"]
    assert m_e["max_force"] < 20.0
    log = read_run(d_e / "run.mcap")
    states = [m for _, m in log.messages("/loop/state")]
    alt = np.array([m["extra"]["altitude"] for m in states])
    h = np.array([m["h"] for m in states])
    s = np.array([m["s"][0] for m in states])
    coll = np.array([m["extra"]["collision"] for m in states])
    assert s[0] == 100.0 and s.min() < 0.05  # reset to 0 at the collision
    assert h[0] < 0.05 and h.max() > 0.9  # h_s(large s) ~ 0, h_s(0) ~ 1
    assert alt.max() > 0.7 and coll.max() == 1.0
    log_i = read_run(d_i / "run.mcap")
    assert max(m["extra"]["altitude"] for _, m in log_i.messages("/loop/state")) < 0.2
    assert max(m["h"] for _, m in log_i.messages("/loop/state")) == 0.0
    scenes = [m for _, m in log.messages("/scene")]
    ids = {e["id"] for sc in scenes for e in sc["entities"]}
    assert {"wrist_force", "object_0", "object_1"} <= ids
    frames = {t["child_frame_id"] for _, m in log.messages("/tf") for t in m["transforms"]}
    assert {"object_0", "object_1"} <= frames
    assert (d_e / "avoid_over_signals.png").is_file()


def test_navigate_angle_runs_with_both_conditions(tmp_path, cli):
    m = run(cli, tmp_path / "e", "task=navigate_angle", "task.duration=6", "seed=1")
    assert m["duration"] <= 6.0 + 1e-6 and m["path_length"] > 0.2
    log = read_run(tmp_path / "e" / "run.mcap")
    s = np.array([msg["s"] for _, msg in log.messages("/loop/state")])
    assert s.shape[1] == 2
    m = run(cli, tmp_path / "i", "task=navigate_angle", "task.duration=6", "seed=1",
            "condition=ignore")
    h = [msg["h"] for _, msg in read_run(tmp_path / "i" / "run.mcap").messages("/loop/state")]
    assert set(h) == {0.5}
    assert (tmp_path / "e" / "navigate_angle_top.png").is_file()


def test_demonstration_recovers_h_and_writes_samples(tmp_path, cli):
    m = run(cli, tmp_path / "d", "task=demo_navigate_angle", "task.duration=8",
            "task.demo_offset=0.02")
    assert m["n_collisions"] == 1
    assert m["eq6_valid_fraction"] > 0.3 and m["eq6_mean_abs_error"] < 0.08
    S, H = load_activation_samples(tmp_path / "d" / "demo_navigate_angle_samples.npz")
    assert S.shape[1] == 2 and H.size == m["n_samples"] > 20
    # obstacle 2 cm to the left: angle ~ asin(0.02 / 0.055) + 0.4 offset; detour right (h < 0.5)
    assert S[:, 1] == pytest.approx(np.full(H.size, 0.37 + 0.4), abs=0.15)
    assert np.median(H[S[:, 0] < 1.5]) < 0.15
    assert (tmp_path / "d" / "demo_navigate_angle_hs.png").is_file()


EXP2A = ["task.duration=8", "seed=0"]


def test_exp2a_teaching_run_records_the_teachers_samples(tmp_path, cli):
    m_t = run(cli, tmp_path / "t", "task=teach_avoid_over", *EXP2A)
    S, H = load_activation_samples(tmp_path / "t" / "teach_avoid_over_samples.npz")
    assert m_t["n_collisions"] >= 1 and H.size == m_t["n_samples"] > 10
    assert H.max() > 0.8  # the teacher pushed the slider up after the collision


@pytest.mark.slow
def test_exp2a_demo_and_demo_condition_run(tmp_path, cli):
    """demo_avoid_over and condition=exp2a_demo end to end."""
    m_d = run(cli, tmp_path / "d", "task=demo_avoid_over", *EXP2A)
    S, H = load_activation_samples(tmp_path / "d" / "demo_avoid_over_samples.npz")
    assert H.size == m_d["n_samples"] > 10
    assert m_d["eq6_valid_fraction"] >= 0.3 and m_d["eq6_mean_abs_error"] < 0.2, m_d
    m_c = run(cli, tmp_path / "c", "task=avoid_over", "condition=exp2a_demo", *EXP2A)
    h = [msg["h"] for _, msg in read_run(tmp_path / "c" / "run.mcap").messages("/loop/state")]
    assert m_c["n_collisions"] >= 1 and max(h) > 0.5  # the demo-learned h_s avoids
