"""The clone's distance field agrees with live clone queries; config and 4-DOF paths."""

import numpy as np
import pybullet as p
import pytest

from emds_lab.estimation import ParticleFilter, ParticleFilterConfig
from emds_lab.estimation.likelihood import LikelihoodParams, log_likelihood, needed_range
from emds_lab.estimation.measurement import aggregate_contacts
from emds_lab.sim.clone_field import FieldMeasurement, measurement_model

from .test_clone import TRUE_POSES, _touch_observations
from .touch_world import NOMINAL_XY


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("EMDS_LAB_CACHE", str(tmp_path / "cache"))


# one object in the fast tier, the others slow
@pytest.mark.parametrize("name", [n if n == "cylinder" else pytest.param(n, marks=pytest.mark.slow)
                                  for n in sorted(TRUE_POSES)])
def test_field_agrees_with_live_queries_on_touches(make_worlds, name):
    true_pose = np.array(TRUE_POSES[name])
    main, clone = make_worlds(name, tuple(true_pose))
    field = FieldMeasurement(clone)
    params = LikelihoodParams()
    rng = np.random.default_rng(0)
    for obs in _touch_observations(main, tuple(true_pose)):
        observed = aggregate_contacts(obs.contacts, clone.link_names)
        field.sync(obs.extra["q"])  # syncs the clone too
        particles = np.vstack([true_pose,
                               true_pose + rng.normal(size=(150, 3)) * [0.01, 0.01, 0.1],
                               np.r_[NOMINAL_XY, 0.0] + rng.uniform(-1, 1, (150, 3))
                               * [0.1, 0.1, np.pi / 2]])
        live = clone.measure(particles)
        fast = field.measure(particles)
        # contact / no-contact verdict per (particle, link)
        agree = (live.distance < params.contact_margin) == (fast.distance < params.contact_margin)
        assert agree.mean() > 0.97
        both = np.isfinite(live.distance) & np.isfinite(fast.distance)
        assert np.median(np.abs(live.distance[both] - fast.distance[both])) < 1e-3
        cos = np.sum(live.normal[both] * fast.normal[both], axis=1)
        assert np.median(cos) > 0.98  # same convention: object -> link
        # the filter's likelihood, with the reach and saturation the filter asks for
        saturate, reach = needed_range(observed, params, clone.query_distance)
        fast_r = field.measure(particles, reach, saturate)
        ll_live = log_likelihood(live, observed, params, clone.query_distance)
        ll_fast = log_likelihood(fast_r, observed, params, clone.query_distance)
        assert np.corrcoef(ll_live, ll_fast)[0, 1] > 0.9
        assert ll_fast[0] > np.median(ll_fast)  # the true pose still scores well


def test_reach_and_saturation_do_not_change_the_likelihood_of_the_live_path(make_worlds):
    true_pose = TRUE_POSES["cylinder"]
    main, clone = make_worlds("cylinder", true_pose)
    obs = next(_touch_observations(main, true_pose))
    observed = aggregate_contacts(obs.contacts, clone.link_names)
    clone.sync(obs.extra["q"])
    params = LikelihoodParams()
    particles = np.array(true_pose) + np.random.default_rng(1).normal(size=(200, 3)) * 0.01
    saturate, reach = needed_range(observed, params, clone.query_distance)
    assert reach[~observed.in_contact].max() < clone.query_distance  # free links ask less
    full = log_likelihood(clone.measure(particles), observed, params, clone.query_distance)
    cut = log_likelihood(clone.measure(particles, reach, saturate), observed, params,
                         clone.query_distance)
    assert np.array_equal(full, cut)


def test_field_is_cached_and_reloaded_identically(make_worlds, tmp_path):
    _, clone = make_worlds("drill", TRUE_POSES["drill"])
    first = FieldMeasurement(clone).field
    files = list((tmp_path / "cache" / "fields").glob("drill-*.npz"))
    assert len(files) == 1
    from emds_lab.sim import distance_field

    distance_field._MEMORY.clear()
    again = FieldMeasurement(clone).field
    assert again is not first
    assert np.array_equal(again.distance, first.distance)
    assert np.array_equal(again.normal, first.normal)


def test_field_grid_matches_a_direct_clone_query(make_worlds):
    _, clone = make_worlds("cross", TRUE_POSES["cross"])
    field = FieldMeasurement(clone).field
    point = p.createCollisionShape(p.GEOM_SPHERE, radius=1e-4, physicsClientId=clone.client_id)
    rng = np.random.default_rng(3)
    idx = [tuple(rng.integers(0, n) for n in field.distance.shape) for _ in range(40)]
    for i, j, k in idx:
        node = field.origin + field.spacing * np.array([i, j, k])
        found = p.getClosestPoints(-1, -1, field.pad, collisionShapeA=point,
                                   collisionShapeB=clone.shape,
                                   collisionShapePositionA=node.tolist(),
                                   collisionShapePositionB=[0, 0, 0],
                                   physicsClientId=clone.client_id)
        expected = min(pt[8] for pt in found) + 1e-4 if found else field.pad
        assert field.distance[i, j, k] == pytest.approx(min(expected, field.pad), abs=1e-9)


def test_unknown_measurement_is_named(make_worlds):
    _, clone = make_worlds("cylinder", TRUE_POSES["cylinder"])
    assert measurement_model(clone, "live") is clone
    with pytest.raises(ValueError, match="estimator.measurement='fast'"):
        measurement_model(clone, "fast")


def test_four_dof_filter_estimates_height_and_is_deterministic(make_worlds):
    true_pose = TRUE_POSES["cylinder"]
    main, clone = make_worlds("cylinder", true_pose)
    observations = list(_touch_observations(main, true_pose))
    field = FieldMeasurement(clone)

    def run(seed):
        cfg = ParticleFilterConfig(n_particles=3000, nominal_xy=NOMINAL_XY, pose_dof=4,
                                   update_period_s=0.0)
        pf = ParticleFilter(cfg, field, np.random.default_rng(seed))
        belief = pf.reset()
        assert belief.particles.shape == (3000, 4) and belief.covariance.shape == (4, 4)
        for obs in observations:
            belief = pf.update(obs)
        return belief

    a, b = run(5), run(5)
    assert np.array_equal(a.particles, b.particles)
    prior_sd = 0.02 / np.sqrt(3.0)
    assert np.sqrt(a.covariance[3, 3]) < prior_sd  # touches told the filter something about dz
    assert np.linalg.norm(a.mean[:2] - np.array(true_pose[:2])) < 0.03
    with pytest.raises(ValueError, match="pose_dof"):
        ParticleFilterConfig(pose_dof=6)


@pytest.mark.slow
def test_link_samples_are_memoised_per_hand_and_equal_a_fresh_cast(make_worlds):
    from emds_lab.sim import surface_samples
    from emds_lab.sim.clone import CloneConfig

    surface_samples._SAMPLES.clear()
    _, first = make_worlds("cylinder", TRUE_POSES["cylinder"])
    _, second = make_worlds("drill", TRUE_POSES["drill"])
    a, b = FieldMeasurement(first), FieldMeasurement(second)
    assert b.samples is a.samples  # same hand, fresh clone: one ray cast per process
    fresh = surface_samples._cast_link_samples(second.client_id, second._query_body,
                                               list(second._query_links), 0.004, 0.012)
    assert np.array_equal(fresh.local, b.samples.local)
    assert np.array_equal(fresh.fine.start, b.samples.fine.start)
    # another sample spacing, or the whole robot as the query body, is another entry
    coarse = FieldMeasurement(second, sample_spacing=0.006)
    assert len(coarse.samples.local) < len(a.samples.local)
    _, robot = make_worlds("cylinder", TRUE_POSES["cylinder"], CloneConfig(query="robot_body"))
    FieldMeasurement(robot)
    assert len(surface_samples._SAMPLES) == 3
