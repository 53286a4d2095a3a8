"""The wrist-yaw rule (symmetry choice, blend) and the un-blocking rule, without physics."""

import math

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from emds_lab.experiments.exp1.unblock import LiftWhenBlocked
from emds_lab.experiments.exp1.wrist import axial_mean, nearest_wrist_yaw, turn_weight
from emds_lab.paths import CONF_DIR
from emds_lab.sim.controller import PALM_DOWN, horizontal_angle, yaw_turned
from emds_lab.tasks.errors import ConfigError
from emds_lab.tasks.validation import validate

PI = math.pi


def test_axial_mean_treats_angles_a_period_apart_as_one():
    # a line's yaw near +pi/2 and near -pi/2 is the same line: the mean is that line, sure
    mean, concentration = axial_mean(np.array([PI / 2 - 0.05, -PI / 2 + 0.05]),
                                     np.ones(2), PI)
    assert abs(abs(mean) - PI / 2) < 1e-9 and concentration == pytest.approx(math.cos(0.1))
    # a plain circular mean of the same angles would say 0 (the wrong line)
    assert abs(math.atan2(np.sin([1.52, -1.52]).sum(), np.cos([1.52, -1.52]).sum())) < 1e-9
    # yaws spread over the whole period: no line, concentration ~ 0
    spread = np.linspace(-PI / 2, PI / 2, 200, endpoint=False)
    assert axial_mean(spread, np.ones(200), PI)[1] < 1e-9
    # weights count; all-zero weights give no direction
    assert axial_mean(np.array([0.3, 1.2]), np.array([1.0, 0.0]), PI)[0] == pytest.approx(0.3)
    assert axial_mean(np.array([0.3]), np.zeros(1), PI) == (0.0, 0.0)


@pytest.mark.parametrize("line, current, period, expected", [
    (1.5, 0.0, PI, 1.5),                  # the short way
    (1.7, 0.0, PI, 1.7 - PI),             # 1.7 rad is the line of -1.44: turn that way
    (1.7, 1.5, PI, 1.7),                  # already turned towards +: keep that side
    (1.0, 0.0, PI / 2, 1.0 - PI / 2),     # a plus sign repeats every pi/2
    (0.2, 3.0, PI, 0.2 + PI),             # the hand's own half turn counts
    (0.4, 0.0, 2 * PI / 3, 0.4),          # object period 2pi/3, hand pi: both tried
    (1.3, 0.0, 2 * PI / 3, 1.3 - PI / 3),  # 1.3 + pi - 2 (2pi/3): both periods combined
])
def test_nearest_wrist_yaw_picks_the_smallest_turn_under_both_symmetries(line, current,
                                                                          period, expected):
    got = nearest_wrist_yaw(line, current, period)
    assert got == pytest.approx(expected)
    # and it is a wrist yaw whose closing line is the wanted one
    k = (got - line) / period
    j = (got - line - PI) / period
    assert min(abs(k - round(k)), abs(j - round(j))) < 1e-9
    # no candidate of either period is nearer to the present yaw
    for shift in (0.0, PI):
        for i in range(-6, 7):
            assert abs(got - current) <= abs(line + shift + i * period - current) + 1e-9


def test_turn_weight_leaves_the_search_alone():
    assert turn_weight(0.0, 0.0, 1.0, 0.05, 0.15) == 0.0          # searching (h = 0)
    assert turn_weight(1.0, 0.0, 0.0, 0.05, 0.15) == 0.0          # yaw unknown
    assert turn_weight(1.0, 0.2, 1.0, 0.05, 0.15) == 0.0          # far from the attractor
    assert turn_weight(1.0, 0.03, 1.0, 0.05, 0.15) == 1.0         # close, sure, grasping
    mid = turn_weight(1.0, 0.10, 1.0, 0.05, 0.15)
    assert mid == pytest.approx(0.5) and turn_weight(0.5, 0.10, 1.0, 0.05, 0.15) == mid
    # full once the modulation dominates and the yaw is known, not only at h = 1
    assert turn_weight(0.5, 0.0, 0.5, 0.05, 0.15) == 1.0
    assert 0.0 < turn_weight(0.1, 0.0, 1.0, 0.05, 0.15) < 0.2


def test_controller_wrist_yaw_turns_the_palm_about_the_vertical():
    for yaw in (-1.4, 0.0, 0.7, 2.0):
        q = yaw_turned(PALM_DOWN, yaw)
        assert sum(v * v for v in q) == pytest.approx(1.0)
        assert horizontal_angle(PALM_DOWN, q) == pytest.approx(yaw)


def _feed(rule, t0, t1, x, attractor, **kw):
    out = []
    for t in np.arange(t0, t1, 0.01):
        out.append(rule.update(t, x, attractor, **kw))
    return out


def test_lift_when_blocked_lifts_a_still_hand_in_contact_and_ends_over_the_estimate():
    att = np.array([0.6, 0.0, 0.8])
    x = np.array([0.6, 0.05, 0.8])  # 5 cm beside the attractor, not moving
    rule = LiftWhenBlocked()
    raises = _feed(rule, 0.0, 0.99, x, att, touching=True, holding=False)
    assert max(raises) == 0.0 and not rule.lifting        # not yet a whole window
    raises = _feed(rule, 0.99, 1.05, x, att, touching=True, holding=False)
    assert rule.lifting and rule.n_lifts == 1 and raises[-1] == pytest.approx(0.08)
    # the lift goes on until the hand stands at the raised attractor
    assert rule.update(1.1, x + [0, 0, 0.04], att, True, False) == pytest.approx(0.08)
    assert rule.update(1.2, att + [0, 0, 0.075], att, False, False) == 0.0
    assert not rule.lifting
    # a hand stuck on top of the object (above the attractor) climbs from where it is
    top = np.array([0.6, 0.02, 0.865])
    _feed(rule, 2.0, 3.1, top, att, touching=True, holding=False)
    assert rule.lifting and rule.update(3.2, top, att, True, False) == pytest.approx(0.145)
    # a lift that cannot get there ends after max_lift_s
    assert rule.update(3.1 + 2.01, top, att, True, False) == 0.0


def test_lift_when_blocked_leaves_moving_holding_and_free_hands_alone():
    att = np.array([0.6, 0.0, 0.8])
    beside = np.array([0.6, 0.05, 0.8])
    rule = LiftWhenBlocked()
    assert max(_feed(rule, 0.0, 3.0, beside, att, touching=False, holding=False)) == 0.0
    assert max(_feed(rule, 3.0, 6.0, beside, att, touching=True, holding=True)) == 0.0
    assert max(_feed(rule, 6.0, 9.0, att, att, touching=True, holding=False)) == 0.0
    rule.reset()
    moving = [rule.update(t, beside + [0, 0.01 * t, 0], att, True, False)
              for t in np.arange(0, 3, 0.01)]
    assert max(moving) == 0.0 and rule.n_lifts == 0
    # a hand holding something is left alone even while the dynamics search ...
    assert max(_feed(rule, 10.0, 12.0, att, att, touching=True, holding=True,
                     searching=True)) == 0.0
    # ... but one touching without holding is lifted then even at its attractor:
    # standing still teaches the filter nothing
    assert max(_feed(rule, 12.0, 13.1, att, att, touching=True, holding=False,
                     searching=True)) > 0.0


@pytest.mark.parametrize("override, key", [
    ("task.unblock.lift_m=-0.1", "task.unblock.lift_m"),
    ("task.unblock.window_s=0", "task.unblock.window_s"),
    ("task.wrist_near=-1", "task.wrist_near"),
    ("object.grasp_period=4.0", "grasp_period"),
])
def test_new_keys_are_checked(override, key):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["task=search_grasp", "object=drill", override])
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        validate(cfg)
