"""The particle filter localises each object from real touches; it is deterministic."""

import numpy as np
import pytest

from emds_lab.estimation.measurement import MeasurementModel
from emds_lab.estimation.particle_filter import ParticleFilter, ParticleFilterConfig
from emds_lab.signals.pf_covariance import PFCovarianceSignal
from emds_lab.types import Estimator, Observation

from .touch_world import NOMINAL_XY, Touch

#: true poses inside the prior box around NOMINAL_XY (x, y, yaw)
TRUE_POSES = {
    "cylinder": (0.65, -0.06, 0.3),
    "cross": (0.54, 0.05, -1.2),
    "drill": (0.67, 0.04, 1.0),
}
TOUCHES = [(0.0, 0.0, 0.10), (90.0, 0.01, 0.12), (-90.0, -0.01, 0.08), (45.0, 0.0, 0.14),
           (-30.0, 0.0, 0.07)]  # approach direction (deg), lateral offset (m), palm height (m)


def _run_touches(main, pf, true_pose, touches=TOUCHES):
    belief = pf.reset()
    for ang, dy, height in touches:
        for obs in main.approach(Touch((true_pose[0], true_pose[1] + dy), ang, height)):
            belief = pf.update(obs)
        belief = pf.update(main.retreat())
    return belief


@pytest.mark.parametrize("name", sorted(TRUE_POSES))
def test_filter_converges_from_scripted_touches(make_worlds, name):
    true_pose = np.array(TRUE_POSES[name])
    main, clone = make_worlds(name, true_pose)
    pf = ParticleFilter(ParticleFilterConfig(nominal_xy=NOMINAL_XY), clone,
                        np.random.default_rng(11))
    signal = PFCovarianceSignal()
    s_prior = signal.update(0.0, None, pf.reset())[0]
    belief = _run_touches(main, pf, true_pose)
    error = np.linalg.norm(belief.mean[:2] - true_pose[:2])
    s_end = signal.update(0.0, None, belief)[0]
    print(f"{name}: position error {error * 100:.2f} cm, s {s_prior:.2f} -> {s_end:.3f}")
    assert 0.8 < s_prior < 1.2
    assert error < 0.015
    assert s_end < 0.25 * s_prior
    if name != "cylinder":  # the cylinder's yaw is not observable
        assert abs(np.angle(np.exp(1j * (belief.mean[2] - true_pose[2])))) < 0.3


def test_sweep_without_contact_depletes_particles(make_worlds):
    """Where the hand passed and felt nothing, the object cannot be: the mass moves away."""
    true_pose = (0.55, 0.08, 0.0)
    main, clone = make_worlds("cylinder", true_pose)
    pf = ParticleFilter(ParticleFilterConfig(nominal_xy=NOMINAL_XY), clone,
                        np.random.default_rng(0))
    prior = pf.reset()

    def in_corridor(belief):
        return float(belief.weights @ (np.abs(belief.particles[:, 1] + 0.05) < 0.03))

    mass_before = in_corridor(prior)
    belief = prior
    for obs in main.approach(Touch((0.72, -0.05), 0.0, 0.10, start_distance=0.3)):
        assert not obs.contacts
        belief = pf.update(obs)
    assert in_corridor(belief) < 0.1 * mass_before
    assert belief.mean[1] > prior.mean[1] + 0.02


def test_same_seed_same_particles_and_global_rng_untouched(make_worlds):
    true_pose = TRUE_POSES["cross"]
    main, clone = make_worlds("cross", true_pose)
    observations = []
    for ang, dy, height in TOUCHES[:2]:
        observations.extend(main.approach(Touch((true_pose[0], true_pose[1] + dy), ang, height)))
    config = ParticleFilterConfig(nominal_xy=NOMINAL_XY, resampler="stratified")

    np.random.seed(99)
    state_before = np.random.get_state()
    runs = []
    for seed in (7, 7, 8):
        pf = ParticleFilter(config, clone, np.random.default_rng(seed))
        pf.reset()
        beliefs = [pf.update(obs) for obs in observations]
        assert any(b.extra["resampled"] for b in beliefs)
        runs.append(beliefs[-1])
    state_after = np.random.get_state()
    assert np.array_equal(runs[0].particles, runs[1].particles)
    assert np.array_equal(runs[0].weights, runs[1].weights)
    assert not np.array_equal(runs[0].particles, runs[2].particles)
    assert np.array_equal(state_before[1], state_after[1]) and state_before[2:] == state_after[2:]


def test_update_period_static_skip_and_errors(make_worlds):
    main, clone = make_worlds("cylinder", TRUE_POSES["cylinder"])
    pf = ParticleFilter(ParticleFilterConfig(nominal_xy=NOMINAL_XY, update_period_s=0.1),
                        clone, np.random.default_rng(0))
    assert isinstance(pf, Estimator) and isinstance(clone, MeasurementModel)
    prior = pf.reset()
    lo = np.array(NOMINAL_XY + (0.0,)) - [0.1, 0.1, np.pi / 2]
    assert np.all(prior.particles >= lo) and np.all(prior.particles <= lo + [0.2, 0.2, np.pi])
    obs = main.retreat()
    first = pf.update(obs)
    assert first.updated and first.extra["n_evaluated"] == 0  # hand far away: all skipped
    too_soon = Observation(obs.t + 0.05, obs.x, obs.xdot, [], extra=obs.extra)
    assert not pf.update(too_soon).updated
    same_pose = Observation(obs.t + 0.2, obs.x, obs.xdot, [], extra=obs.extra)
    assert not pf.update(same_pose).updated  # nothing moved: not fused twice
    with pytest.raises(KeyError, match="extra\\['q'\\]"):
        moved = Observation(obs.t + 0.5, obs.x, obs.xdot, [], extra={})
        pf.update(moved)
    with pytest.raises(ValueError, match="ess_threshold"):
        ParticleFilterConfig(ess_threshold=0.0)


def test_lost_filter_recovers_from_an_unexplained_contact(make_worlds):
    true_pose = np.array(TRUE_POSES["cylinder"])
    main, clone = make_worlds("cylinder", true_pose)
    observations = list(main.approach(Touch(tuple(true_pose[:2]), 0.0, 0.10), push=2))
    assert observations[-1].contacts and observations[-3].contacts
    errors = {}
    for fraction in (0.5, 0.0):
        pf = ParticleFilter(ParticleFilterConfig(nominal_xy=NOMINAL_XY, recovery_fraction=fraction),
                            clone, np.random.default_rng(4))
        pf.reset()
        # a filter that lost the object: every particle about 9 cm away from it
        rng = np.random.default_rng(0)
        pf.particles_ = np.column_stack(
            [np.full(300, 0.56), np.full(300, 0.05), rng.uniform(-1.5, 1.5, 300)]
        ) + rng.normal(size=(300, 3)) * 0.003
        beliefs = [pf.update(obs) for obs in observations]
        assert any(b.extra["recovered"] for b in beliefs) == (fraction > 0)
        errors[fraction] = np.linalg.norm(beliefs[-1].mean[:2] - true_pose[:2])
    assert errors[0.0] > 0.06  # without recovery the filter stays lost
    assert errors[0.5] < 0.02


def test_bottleneck_reseeding_keeps_the_poses_along_the_drill_body(make_worlds):
    """One touch on the side of the drill's body says where its axis is, not where along it
    the object lies. Few of 300 prior particles explain it; resampling alone copies those
    few, re-seeding at the bottleneck (``reseed_ess``) draws many more poses that explain
    the touch, so the particles cover more places along the body."""
    true_pose = np.array(TRUE_POSES["drill"])
    main, clone = make_worlds("drill", true_pose)
    axis = np.array([np.cos(true_pose[2]), np.sin(true_pose[2])])
    touch = Touch(tuple(true_pose[:2] + 0.02 * axis), np.degrees(true_pose[2]) + 90.0, 0.19)
    observations = list(main.approach(touch))
    assert any(obs.contacts for obs in observations)
    covered, spread = {}, {}
    for reseed_ess in (0.0, 0.1):
        config = ParticleFilterConfig(nominal_xy=NOMINAL_XY, reseed_ess=reseed_ess,
                                      recovery_candidates=10000)
        bins, stds = [], []
        for seed in range(4):
            pf = ParticleFilter(config, clone, np.random.default_rng(seed))
            pf.reset()
            beliefs = [pf.update(obs) for obs in observations]
            assert sum(b.extra["recovered"] for b in beliefs) == (1 if reseed_ess else 0)
            along = (beliefs[-1].particles[:, :2] - true_pose[:2]) @ axis
            weights = beliefs[-1].weights
            mean = weights @ along
            stds.append(float(np.sqrt(weights @ (along - mean) ** 2)))
            bins.append(len(np.unique(np.round(along, 2))))  # distinct 1-cm places
        covered[reseed_ess], spread[reseed_ess] = np.mean(bins), np.mean(stds)
    print(f"places along the body: {covered}; along-body std (m): {spread}")
    assert covered[0.1] > 1.3 * covered[0.0]
    assert spread[0.1] > spread[0.0]


def test_reseed_ess_is_validated():
    with pytest.raises(ValueError, match="reseed_ess"):
        ParticleFilterConfig(reseed_ess=1.5)
