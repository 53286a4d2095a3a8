"""Real closed-loop trials on the cylinder (PyBullet, particle filter, shipped GP h_s)."""

import json

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from emds_lab.experiments.exp1.metrics import METRIC_KEYS
from emds_lab.log import read_run
from emds_lab.paths import CONF_DIR
from emds_lab.tasks.runner import run_task

TABLE = 0.6
GRASP_Z = 0.17  # cylinder height 0.20 - grasp depth 0.03
CLEARANCE = 0.08


def _run(*overrides: str):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["task=search_grasp", "task.plot=false",
                                           "log.enabled=false", *overrides])
    return run_task(cfg, None)


@pytest.fixture(scope="module")
def emds_trial():
    # seed 1: the cylinder is drawn 4.6 cm from the prior mean, so the first sweep misses
    # its centre and the filter needs a real contact to localise it
    return _run("seed=1", "task.duration=14")


def test_emds_with_the_learned_hs_estimates_reaches_and_grasps(emds_trial):
    m, traj = emds_trial.metrics, emds_trial.trajectory
    assert m["time_to_estimate"] is not None and m["time_to_reach"] is not None
    assert m["time_to_estimate"] < m["time_to_reach"] < 14.0
    assert m["grasped"] and m["n_contacts"] >= 1 and m["n_filter_updates"] > 5
    assert m["final_estimate_error"] < 0.015
    # EMDS searches at the grasp height while uncertain (h ~ 0), rises only after
    t_est = m["time_to_estimate"]
    searching = traj.t < t_est - 0.5
    assert np.max(traj.h[searching]) < 0.3
    assert np.ptp(traj.extra["altitude"][searching]) < 0.02
    assert np.max(traj.h[traj.t > t_est + 1.0]) > 0.8
    assert traj.s[0, 0] > 0.9 and traj.s[-1, 0] < 0.3


def test_lmds_approaches_from_above():
    res = _run("seed=1", "task.duration=15", "condition=lmds", "task.stop_after_grasp=0.5")
    m, traj = res.metrics, res.trajectory
    alt, t = traj.extra["altitude"], traj.t
    rho = np.linalg.norm(traj.x[:, :2] - traj.attractor[:, :2], axis=1)
    assert np.all(traj.h == 1.0)
    assert alt[0] == pytest.approx(GRASP_Z, abs=0.005)
    # climbs first: at the clearance above the grasp height within 2 s
    assert alt[t < 2.0].max() > GRASP_Z + CLEARANCE - 0.01
    # travels level at that height until it is over the estimate
    over = np.flatnonzero(rho < 0.02)[0]
    travel = (t > 2.0) & (t < t[over])
    assert travel.any() and alt[travel].min() > GRASP_Z + CLEARANCE - 0.02
    # and it reaches the object from above: it descends onto it in the last 2 s before
    assert m["time_to_reach"] is not None and m["grasped"]
    k = int(np.searchsorted(t, m["time_to_reach"]))
    before = (t > t[k] - 2.0) & (t <= t[k])
    assert alt[before].max() > alt[k] + 0.02
    assert alt[k] < GRASP_Z + 0.03


@pytest.fixture(scope="module")
def cli_trial(tmp_path_factory):
    """A 4-s trial through the CLI: (the process, its run directory)."""
    from tests.conftest import run_cli

    run_dir = tmp_path_factory.mktemp("cli_trial") / "run"
    proc = run_cli("emds_lab.cli", "task=search_grasp", "task.duration=4",
                   f"hydra.run.dir={run_dir}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc, run_dir


def test_cli_trial_writes_mcap_and_metrics(cli_trial):
    proc, run_dir = cli_trial
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert set(METRIC_KEYS) <= set(metrics)
    assert metrics["n_filter_updates"] >= 5
    printed = json.loads(proc.stdout.strip().splitlines()[-1])
    assert printed["n_filter_updates"] == metrics["n_filter_updates"]
    log = read_run(run_dir / "run.mcap")
    topics = log.topics()
    for topic, schema in (("/loop/state", "emds_lab.LoopState"),
                          ("/filter/particles", "foxglove.PointCloud"),
                          ("/filter/estimate", "foxglove.FrameTransforms"),
                          ("/filter/timing", "emds_lab.FilterTiming"),
                          ("/tf", "foxglove.FrameTransforms"), ("/metrics", "emds_lab.Metrics")):
        assert topic in topics and log.schema(topic) == schema
    states = log.messages("/loop/state")
    assert len(states) == 401
    alt = [m["extra"]["altitude"] for _, m in states]
    assert all(0.1 < a < 0.4 for a in alt)
    assert {"s", "h"} <= set(states[-1][1])
    timing = log.messages("/filter/timing")
    assert len(timing) == metrics["n_filter_updates"]
    assert (run_dir / "fig7_s_h_altitude.png").stat().st_size > 10_000


def test_foxglove_layout_shows_logged_topics_and_fields(cli_trial):
    from emds_lab.paths import CONF_DIR

    layout = json.loads((CONF_DIR / "foxglove" / "exp1_layout.json").read_text())
    panels = layout["configById"]
    log = read_run(cli_trial[1] / "run.mcap")
    topics = log.topics()
    assert set(panels["3D!exp1"]["topics"]) <= set(topics)
    plotted = [p["value"] for k, v in panels.items() if k.startswith("Plot!") for p in v["paths"]]
    assert {"/loop/state.s[0]", "/loop/state.h", "/loop/state.extra.altitude"} <= set(plotted)
    for path in plotted:
        topic, _, field = path.partition(".")
        assert topic in topics, path
        msg = log.messages(topic)[-1][1]
        for part in field.replace("[0]", "").split("."):
            assert part in msg, path
            msg = msg[part]
    # every panel of the configById is placed in the layout tree, and only those
    placed = set()

    def walk(node):
        if isinstance(node, str):
            placed.add(node)
        else:
            walk(node["first"])
            walk(node["second"])

    walk(layout["layout"])
    assert placed == set(panels)
