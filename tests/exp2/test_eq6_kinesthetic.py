"""Eq. 6 on demonstrations that are not the EMDS's own output (issue 13, point 5).

A person-like demonstrator guides the real PyBullet arm along a waypoint path (minimum-jerk
segments at jittered speeds, tremor, drift correction); eq. 6 recovers h from the measured
velocities and is scored against the h the planned heading means in the Exp. 2b field.
"""

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from emds_lab.experiments.exp2.kinesthetic import (
    DemonstratorConfig,
    WaypointDemonstrator,
    eq6_on_demonstration,
    intended_h,
    lateral_detour_path,
    min_jerk_profile,
)
from emds_lab.paths import CONF_DIR
from emds_lab.tasks.base import build_component, build_ds


@pytest.fixture(scope="module")
def exp2b():
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["task=navigate_angle", "plant.world.objects=[]",
                                           "log.enabled=false"])
    plant = build_component(cfg, "plant", rng=np.random.default_rng(0))
    yield cfg, build_ds(cfg), plant
    plant.close()


def test_min_jerk_and_intended_h():
    pos, vel = min_jerk_profile(np.array([0.0, 0.5, 1.0]))
    assert pos == pytest.approx([0.0, 0.5, 1.0]) and vel == pytest.approx([0.0, 1.875, 0.0])
    axis = np.array([0.0, 1.0, 0.0])
    alpha = np.deg2rad(35.0)
    v = np.array([[0.0, 1.0, 0.0], [-np.sin(alpha), np.cos(alpha), 0.0],
                  [np.sin(alpha), np.cos(alpha), 0.0]])
    # straight = 0.5; turned left (+alpha) = 1; turned right (-alpha) = 0
    assert intended_h(v, axis, alpha) == pytest.approx([0.5, 1.0, 0.0])


def test_demonstrator_is_not_the_emds(exp2b):
    cfg, ds, _ = exp2b
    x0, goal = np.array(cfg.task.x0), np.array(cfg.task.target)
    demo = WaypointDemonstrator(lateral_detour_path(x0, goal, 0.38, 0.62, 0.3),
                                DemonstratorConfig(), np.random.default_rng(1))
    t = np.linspace(0.0, demo.duration, 400)
    V = np.array([demo.plan(ti)[1] for ti in t])
    speed = np.linalg.norm(V, axis=1)
    # human timing: stops at every waypoint, peaks near 1.9x the segment's mean speed
    assert speed.min() < 1e-3 and 0.06 < speed.max() < 0.15
    X = np.array([demo.plan(ti)[0] for ti in t])
    emds = ds.velocity_at_h(X, 0.5)
    cos = np.sum(emds * V, axis=1) / (np.linalg.norm(emds, axis=1) * speed + 1e-12)
    assert np.mean(cos < 0.99) > 0.15  # the detour's headings are its own
    field_speed = np.linalg.norm(emds, axis=1)
    ratio = speed[field_speed > 0.01] / field_speed[field_speed > 0.01]
    assert ratio.size > 200 and np.std(ratio) > 0.2  # and so is its speed profile


@pytest.mark.parametrize("seed, heading", [(0, -0.25), (1, 0.3), (2, -0.4)])
def test_eq6_recovers_h_from_kinesthetic_demonstrations(exp2b, seed, heading):
    cfg, ds, plant = exp2b
    res = eq6_on_demonstration(
        plant, ds, np.array(cfg.task.x0), np.array(cfg.task.target),
        np.array(cfg.od.region.center), float(cfg.od.region.inner_radius),
        np.deg2rad(cfg.od.alpha_deg), heading, np.random.default_rng(seed))
    assert res["n_points"] > 40
    # most points must be usable: the skips may not hide the result
    assert res["usable_fraction"] >= 0.5, res
    assert res["median_error"] < 0.06 and res["mean_error"] < 0.1, res
