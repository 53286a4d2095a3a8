"""The collision detector and the two contact s-sources (scripted and real PyBullet pushes)."""

import math

import numpy as np
import pytest

from emds_lab.signals.contact import (
    CollisionDetector,
    ContactAngleSignal,
    ContactTimerSignal,
    contact_angle,
)
from emds_lab.sim.plant import PyBulletPlant
from emds_lab.types import Observation

DT = 0.01


def obs(t, force, velocity=(0.0, 0.07, 0.0)):
    return Observation(t=t, x=np.zeros(3), xdot=np.asarray(velocity, float),
                       wrench=np.r_[np.asarray(force, float), np.zeros(3)])


def test_detector_threshold_hysteresis_and_debounce():
    det = CollisionDetector(on_threshold=1.0, off_threshold=0.4, debounce=2)
    seq = [0.0, 1.5, 0.0, 1.5, 1.5, 0.8, 0.8, 0.6, 0.3, 0.3, 0.3, 1.2, 1.2]
    states, onsets = [], []
    for k, f in enumerate(seq):
        states.append(det.update(k * DT, [f, 0.0, 0.0]))
        onsets.append(det.onset)
    # one-sample spike ignored; on after 2 samples above 1 N; stays on between 0.4 and 1 N
    # (hysteresis); off after 2 samples below 0.4 N; a second collision later.
    assert states == [False, False, False, False, True, True, True, True, True, False, False,
                      False, True]
    assert np.flatnonzero(onsets).tolist() == [4, 12]
    assert det.n_onsets == 2 and det.last_onset_t == pytest.approx(12 * DT)


def test_detector_rejects_bad_thresholds():
    with pytest.raises(ValueError, match="off_threshold"):
        CollisionDetector(on_threshold=1.0, off_threshold=1.0)


def test_contact_timer_values():
    sig = ContactTimerSignal(before_first=100.0, debounce=1)
    sig.reset()
    values = [sig.update(k * DT, obs(k * DT, [0, -3.0 if k in (50, 51) else 0, 0]))[0]
              for k in range(120)]
    assert values[49] == 100.0
    assert values[50] == pytest.approx(0.0)
    assert values[119] == pytest.approx(69 * DT)  # time since the onset, not the release
    sig.reset()
    assert sig.update(0.0, obs(0.0, [0, 0, 0]))[0] == 100.0


@pytest.mark.parametrize("offset", [0.0, 0.4])
@pytest.mark.parametrize("side,expected_sign", [("left", 1), ("right", -1), ("front", 0)])
def test_contact_angle_sign_and_offset(side, expected_sign, offset):
    # travel +y; the left of the path is -x. An obstacle on the left pushes the probe
    # backwards and to the right (+x): force (+a, -b).
    true = {"left": 0.5, "right": -0.5, "front": 0.0}[side]
    force = 3.0 * np.array([math.sin(true), -math.cos(true), 0.2])
    sig = ContactAngleSignal(offset=offset, debounce=1)
    sig.reset()
    before = sig.update(0.0, obs(0.0, [0, 0, 0]))
    assert before.tolist() == [100.0, 0.0]
    s = sig.update(DT, obs(DT, force))
    assert s[0] == pytest.approx(0.0)
    assert s[1] == pytest.approx(true + offset, abs=1e-9)
    assert np.sign(round(s[1] - offset, 9)) == expected_sign
    # the angle is held after the contact ends, the timer runs on
    s2 = sig.update(0.5, obs(0.5, [0, 0, 0], velocity=(0.07, 0.0, 0.0)))
    assert s2[1] == pytest.approx(s[1]) and s2[0] == pytest.approx(0.5 - DT)


def test_contact_angle_uses_direction_of_travel_and_wraps():
    # travelling +x, obstacle on the left (+y): force pushes towards -y and back (-x)
    assert contact_angle([-1.0, -1.0, 0], [0.07, 0, 0]) == pytest.approx(math.pi / 4)
    sig = ContactAngleSignal(offset=3.0, debounce=1)
    sig.reset()
    s = sig.update(0.0, obs(0.0, 3.0 * np.array([math.sin(0.5), -math.cos(0.5), 0])))
    assert s[1] == pytest.approx(0.5 + 3.0 - 2 * math.pi)


def test_signal_without_wrench_names_the_key():
    sig = ContactTimerSignal()
    with pytest.raises(ValueError, match="read_wrench"):
        sig.update(0.0, Observation(t=0.0, x=np.zeros(3), xdot=np.zeros(3)))


def _probe(objects):
    return PyBulletPlant.from_config(
        world={"end_effector": "probe", "objects": objects}, plant={},
        rng=np.random.default_rng(0))


def _drive(plant, velocity, seconds, signal):
    plant.command(np.zeros(3))
    out = []
    for _ in range(int(round(seconds / plant.dt))):
        plant.command(np.asarray(velocity, float))
        plant.step()
        o = plant.observe()
        out.append((o, signal.update(o.t, o, None), signal.detector.in_contact))
    return out


def test_free_motion_never_fires_on_the_real_sensor():
    plant = _probe([{"name": "cylinder", "pose": [0.9, 0.4, 0.0], "fixed": True}])
    try:
        plant.reset(np.array([0.55, -0.2, 0.75]))
        sig = ContactTimerSignal()
        sig.reset()
        # accelerate, cruise, stop, turn: inertial forces stay below the threshold
        rows = (_drive(plant, [0, 0.07, 0], 2.0, sig) + _drive(plant, [0, 0, 0.07], 1.0, sig)
                + _drive(plant, [0, -0.07, -0.05], 1.5, sig))
    finally:
        plant.close()
    assert not any(c for _, _, c in rows)
    assert all(s[0] == 100.0 for _, s, _ in rows)
    # abrupt turns give inertial readings up to ~0.55 N: below the 1 N onset threshold
    assert max(np.linalg.norm(o.wrench[:3]) for o, _, _ in rows) < 0.8


def test_scripted_push_fires_with_the_right_angle():
    # a fixed cylinder 3 cm to the LEFT (-x) of a probe travelling +y
    plant = _probe([{"name": "cylinder", "pose": [0.52, 0.0, 0.0], "fixed": True}])
    try:
        plant.reset(np.array([0.55, -0.15, 0.72]))
        sig = ContactAngleSignal(offset=0.4)
        sig.reset()
        rows = _drive(plant, [0, 0.07, 0], 3.0, sig)
    finally:
        plant.close()
    flags = np.array([c for _, _, c in rows])
    assert flags.any() and not flags[:50].any()  # 0.15 m - 0.055 m at 7 cm/s: after 1.3 s
    onset = int(np.argmax(flags))
    s = rows[-1][1]
    assert s[0] == pytest.approx((len(rows) - 1 - onset) * plant.dt, abs=1e-6)
    # the normal would read asin(0.03 / 0.055) = 0.58 rad; friction on the fixed cylinder
    # turns the sensed force towards the backward direction (measured about 0.23 rad)
    assert 0.1 < s[1] - 0.4 < math.asin(0.03 / 0.055) + 0.1  # obstacle on the left: > 0
