"""Exp. 2 programmed dynamics (pure numpy) and eq. 6 on a demonstrator with a known h."""

import numpy as np
import pytest

from emds_lab.ds import EMDS, LinearDS
from emds_lab.experiments.exp2.components import (
    deflected_od,
    lateral_modulation,
    over_obstacle_modulation,
)
from emds_lab.learning import estimate_activation

START, TARGET = np.array([0.55, -0.3, 0.72]), np.array([0.55, 0.3, 0.72])
REGION = {"center": [0.55, 0.0, 0.72], "radius": 0.22, "inner_radius": 0.1}


def avoid_ds():
    od = LinearDS(np.eye(3), TARGET, max_speed=0.07)
    return EMDS(od, over_obstacle_modulation(START, TARGET, z_safe=0.9))


def lateral_ds():
    return EMDS(deflected_od(1.0, TARGET, 35.0, REGION), lateral_modulation(35.0, REGION))


def rollout(ds, h, x0=START, seconds=30.0, dt=0.01):
    x, path = np.array(x0, float), [np.array(x0, float)]
    for _ in range(int(seconds / dt)):
        x = x + dt * ds.velocity_at_h(x, h)
        path.append(x.copy())
    return np.array(path)


@pytest.mark.parametrize("make", [avoid_ds, lateral_ds])
def test_full_rank_and_target_kept(make):
    ds = make()
    rng = np.random.default_rng(0)
    X = TARGET + rng.uniform(-0.4, 0.4, size=(500, 3)) * [0.5, 1, 0.5]
    for h in (0.0, 0.3, 1.0):
        det = np.linalg.det(ds.modulation.matrix(X, h, ds.attractor))
        assert np.all(det > 0.99)  # rotations only (kappa = 0)
        assert np.allclose(ds.velocity_at_h(TARGET, h), 0.0)
        # exactly the original dynamics near the target (locality switched off)
        near = TARGET + rng.uniform(-0.03, 0.03, size=(50, 3))
        assert np.allclose(ds.velocity_at_h(near, h), ds.od(near))


def test_avoid_over_goes_up_and_back_then_converges():
    ds = avoid_ds()
    over, straight = rollout(ds, 1.0), rollout(ds, 0.0)
    assert np.linalg.norm(over[-1] - TARGET) < 0.005
    assert np.linalg.norm(straight[-1] - TARGET) < 0.005
    assert over[:, 2].max() > 0.88  # climbs to z_safe (above both obstacles, < 0.83 m)
    assert over[:, 1].min() < START[1] - 0.02  # moves back first
    assert np.ptp(straight[:, 2]) < 1e-9  # h = 0: the straight line
    mid = np.abs(over[:, 1] - 0.0).argmin()
    assert over[mid, 2] > 0.86  # above the obstacles in the middle of the path


def test_lateral_fields_heading_is_linear_in_h():
    ds = lateral_ds()
    x = np.array([0.55, -0.02, 0.72])  # in the region's plateau, f along +y
    headings = [np.arctan2(-ds.velocity_at_h(x, h)[0], ds.velocity_at_h(x, h)[1])
                for h in (0.0, 0.5, 1.0)]
    # heading measured counter-clockwise from +y seen from above (+x is to the right)
    assert headings == pytest.approx(np.deg2rad([-35.0, 0.0, 35.0]), abs=1e-6)
    for h, side in ((0.0, 1.0), (1.0, -1.0)):  # h = 0: detour to the right (+x)
        path = rollout(ds, h)
        assert np.linalg.norm(path[-1] - TARGET) < 0.005
        assert (side * (path[:, 0] - 0.55)).max() > 0.08
        assert (side * (path[:, 0] - 0.55)).min() > -1e-9
    assert np.abs(rollout(ds, 0.5)[:, 0] - 0.55).max() < 1e-9  # straight at h = 0.5


@pytest.mark.parametrize("make", [avoid_ds, lateral_ds])
def test_eq6_recovers_a_known_demonstrator_h(make):
    ds = make()
    rng = np.random.default_rng(3)
    # demonstrator: h(t) a smooth profile, velocity = EMDS at that h plus 2 mm/s noise
    t = np.arange(0, 12, 0.05)
    h_true = np.clip(1.0 - (t - 3) / 4, 0, 1) if make is avoid_ds else 0.5 + 0.4 * np.sin(t)
    x, X, V = START.copy(), [], []
    for h in h_true:
        v = ds.velocity_at_h(x, h)
        X.append(x.copy())
        V.append(v + rng.normal(0, 0.002, 3))
        x = x + 0.05 * v
    est = estimate_activation(ds, np.array(X), np.array(V))
    assert est.valid.mean() > 0.4
    err = np.abs(est.h[est.valid] - h_true[est.valid])
    assert err.mean() < 0.05 and np.percentile(err, 90) < 0.12
