"""Eq. 6 on demonstrations that are not the EMDS's own output.

A person-like demonstrator guides the real PyBullet arm along a waypoint path (minimum-jerk
segments at jittered speeds, tremor, drift correction); eq. 6 recovers h from the measured
velocities and is scored against the h the planned heading means in the Exp. 2b field.
"""

from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from emds_lab.experiments.exp2.kinesthetic import (
    DemonstratorConfig,
    WaypointDemonstrator,
    detour_heading,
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


#: The demonstrations of the results page (docs/results/eq6.md: ``--seeds 0:8``).
PAGE_SEEDS = range(0, 8)


def test_the_seeds_are_those_of_the_results_page():
    page = (Path(__file__).resolve().parents[2] / "docs" / "results" / "eq6.md").read_text()
    assert f"Seeds {PAGE_SEEDS.start}:{PAGE_SEEDS.stop};" in page


@pytest.fixture(scope="module")
def page_demonstrations(exp2b):
    """Eq. 6 on each demonstration of the results page, drawn as the page draws them."""
    cfg, ds, plant = exp2b
    out = {}
    for seed in PAGE_SEEDS:
        rng = np.random.default_rng(seed)
        out[seed] = eq6_on_demonstration(
            plant, ds, np.array(cfg.task.x0), np.array(cfg.task.target),
            np.array(cfg.od.region.center), float(cfg.od.region.inner_radius),
            np.deg2rad(cfg.od.alpha_deg), detour_heading(rng), rng)
    return out


@pytest.mark.parametrize("seed", PAGE_SEEDS)
def test_eq6_recovers_h_from_kinesthetic_demonstrations(page_demonstrations, seed):
    """What holds on every demonstration of the results page, each a property of eq. 6:

    - it tells the detour's direction: wherever the person turned off the straight line
      (intended h more than 0.1 from 0.5), the recovered h lies on the same side of 0.5;
    - it knows where the h varies: its median error is at most half that of the best
      constant guess (the median intended h) on the same points;
    - it gives up only for the person's speed: every skipped point is ``unexplained`` (no
      h brings G_x(h) within half the measured speed, e.g. at the stops), none for a
      degenerate field (``small_f``, ``insensitive``, ``ambiguous``);
    - it leaves evidence: a third of the judged points or more get an h.
    """
    res = page_demonstrations[seed]
    assert res["n_points"] > 40, res
    assert res["side_agreement"] == 1.0, res
    assert res["median_error"] <= 0.5 * res["baseline_median_error"], res
    others = {k: v for k, v in res.items()
              if k.startswith("skipped_") and k != "skipped_unexplained" and v}
    assert not others, res
    assert res["usable_fraction"] >= 1 / 3 and res["n_usable"] == round(
        res["usable_fraction"] * res["n_points"]), res


def test_the_page_demonstrations_turn_both_ways(page_demonstrations):
    """The properties above are checked on detours to both sides, at small and large
    headings (not one case repeated)."""
    headings = np.array([r["heading"] for r in page_demonstrations.values()])
    assert (headings > 0).any() and (headings < 0).any()
    assert np.ptp(np.abs(headings)) > 0.15
