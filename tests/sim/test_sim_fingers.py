"""Finger DS coupled to the arm; compliant stop at contact."""

import numpy as np
import pytest

from emds_lab.sim.fingers import FingerConfig, closure_target
from emds_lab.sim.world import ObjectConfig

from .helpers import TABLE, make_plant

GRASP = np.array([0.6, 0.0, TABLE + 0.17])  # 3 cm below the cylinder's top
FORCE_BOUND = 1.0  # N per tactile link, over 50 ms; the torque limit alone allows ~3 N at the tip
# A single control step can hold a contact impact: a finger whose contact flickers off for a
# step closes again and strikes the object. Over 15 cylinder offsets (+-2 cm) such samples
# reached 9.9 N with the previous fingertips (13 of 15 poses above 1 N) and 5.0 N with the
# capsules (8 of 15); their 50-ms means stayed under 2.0 and 1.1 N.
IMPACT_BOUND = 5.0  # N per tactile link, one control step


def test_closure_target_grows_as_the_hand_nears():
    cfg = FingerConfig()
    d = np.linspace(0.0, 0.2, 50)
    c = np.array([closure_target(x, cfg) for x in d])
    assert np.all(np.diff(c) < 0)
    assert c[0] > 0.9 * cfg.max_closure and c[-1] < 1e-6
    assert closure_target(cfg.closure_distance, cfg) == pytest.approx(cfg.max_closure / 2)
    assert closure_target(np.inf, cfg) == 0.0


def _approach_and_close(objects):
    plant = make_plant("hand", objects)
    plant.reset(GRASP + [0.0, 0.0, 0.12])
    plant.set_attractor(GRASP)
    history = []
    for _ in range(int(4.5 / plant.dt)):
        obs = plant.observe()
        plant.command(np.clip(2.0 * (GRASP - obs.x), -0.05, 0.05))
        plant.step()
        history.append(obs)
    return plant, history


def test_fingers_close_fully_in_free_space():
    plant, history = _approach_and_close([])
    try:
        last = history[-1]
        assert last.extra["finger_closure"] > 0.9
        q = last.extra["q"][7:]
        assert np.allclose(q, last.extra["finger_targets"], atol=0.05)
        assert np.all(
            q
            > plant.robot.finger_open
            + 0.8 * (plant.robot.finger_closed - plant.robot.finger_open)
            - 0.05
        )
    finally:
        plant.close()


def test_fingers_stop_at_contact_on_the_cylinder_with_low_force():
    plant, history = _approach_and_close([ObjectConfig("cylinder", pose=(0.6, 0.0, 0.0))])
    try:
        robot = plant.robot
        touched = {c.link for o in history for c in o.contacts}
        fingers_touching = {name.split("_")[0] for name in touched if name != "palm"}
        assert fingers_touching == {"thumb", "index", "middle"}
        links = sorted(touched)
        force = np.array([[sum(c.force for c in o.contacts if c.link == link) for link in links]
                          for o in history])  # (steps, links), N
        window = max(1, round(0.05 / plant.dt))
        smoothed = np.array([force[k:k + window].mean(axis=0)
                             for k in range(len(force) - window + 1)])
        assert smoothed.max() < FORCE_BOUND, f"50-ms contact force {smoothed.max():.2f} N"
        assert force.max() < IMPACT_BOUND, f"peak contact force {force.max():.2f} N"
        last = history[-1]
        assert last.extra["finger_closure"] > 0.9  # the DS asks for a closed hand...
        q = last.extra["q"][7:]
        nominal = robot.finger_open + last.extra["finger_closure"] * (
            robot.finger_closed - robot.finger_open
        )
        assert np.all(q < nominal - 0.3)  # ...but every finger stopped well short of it
        still = history[-100]  # and stays put over the last second
        assert np.abs(q - still.extra["q"][7:]).max() < 0.02
        assert np.linalg.norm(last.x - GRASP) < 0.01
    finally:
        plant.close()
