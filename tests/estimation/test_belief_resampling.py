"""Weighted pose statistics and deterministic resampling (checked against filterpy)."""

import numpy as np
import pytest
from filterpy.monte_carlo import stratified_resample, systematic_resample

from emds_lab.estimation.belief import (
    effective_sample_size,
    normalize_log_weights,
    weighted_pose_stats,
    wrap_angle,
)
from emds_lab.estimation.resampling import indices_at, resample_indices


def test_circular_mean_across_the_wrap():
    particles = np.array([[0.0, 0.0, np.pi - 0.1], [0.2, 0.4, -np.pi + 0.1]])
    mean, cov = weighted_pose_stats(particles, np.array([0.5, 0.5]))
    assert abs(wrap_angle(mean[2] - np.pi)) < 1e-12
    assert mean[:2] == pytest.approx([0.1, 0.2])
    # yaw residuals are +-0.1 after wrapping, not +-(pi - 0.1)
    assert cov[2, 2] == pytest.approx(0.01)
    assert cov[0, 1] == pytest.approx(0.5 * (0.1 * 0.2) * 2)


def test_covariance_matches_numpy_for_equal_weights():
    rng = np.random.default_rng(3)
    particles = rng.normal(size=(500, 3)) * [0.02, 0.05, 0.3]
    weights = np.full(500, 1 / 500)
    _, cov = weighted_pose_stats(particles, weights)
    assert np.allclose(cov, np.cov(particles.T, bias=True), atol=1e-12)


def test_effective_sample_size_bounds():
    assert effective_sample_size(np.full(40, 1 / 40)) == pytest.approx(40)
    one_hot = np.zeros(40)
    one_hot[7] = 1.0
    assert effective_sample_size(one_hot) == pytest.approx(1)
    weights = normalize_log_weights(np.array([-1000.0, -1000.0, 0.0]))
    assert weights.sum() == pytest.approx(1) and weights[2] == pytest.approx(1)


@pytest.mark.parametrize("method", ["systematic", "stratified"])
def test_resampling_is_seeded_and_leaves_global_state(method):
    weights = normalize_log_weights(np.random.default_rng(0).normal(size=300) * 3)
    np.random.seed(1234)
    before = np.random.get_state()
    a = resample_indices(weights, method, np.random.default_rng(42))
    after = np.random.get_state()
    b = resample_indices(weights, method, np.random.default_rng(42))
    c = resample_indices(weights, method, np.random.default_rng(43))
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert before[0] == after[0] and np.array_equal(before[1], after[1]) and before[2:] == after[2:]
    # heavy particles are kept about N * w times (low-variance resamplers: +-1)
    counts = np.bincount(a, minlength=300)
    assert np.all(np.abs(counts - 300 * weights) < 2.0)


@pytest.mark.parametrize("seed", range(5))
def test_resamplers_give_filterpys_indices_for_the_same_uniforms(seed):
    weights = normalize_log_weights(np.random.default_rng(seed).normal(size=257) * 2)
    n = len(weights)
    np.random.seed(seed)
    expected_sys = systematic_resample(weights * (1 + 1e-10))
    np.random.seed(seed)
    u = np.random.random()
    assert np.array_equal(indices_at(weights, (u + np.arange(n)) / n), expected_sys)
    np.random.seed(seed)
    expected_strat = stratified_resample(weights * (1 + 1e-10))
    np.random.seed(seed)
    u_k = np.random.random(n)
    assert np.array_equal(indices_at(weights, (u_k + np.arange(n)) / n), expected_strat)


def test_resampling_never_touches_the_global_rng():
    np.random.seed(99)
    expected = np.random.random(3)
    np.random.seed(99)
    weights = np.full(50, 1 / 50)
    for method in ("systematic", "stratified"):
        resample_indices(weights, method, np.random.default_rng(0))
    assert np.array_equal(np.random.random(3), expected)


def test_resampling_survives_weights_summing_below_one():
    weights = np.full(1000, 1.0 / 1000) * (1 - 1e-12)  # cumsum[-1] < 1 by round-off
    for seed in range(20):
        idx = resample_indices(weights, "systematic", np.random.default_rng(seed))
        assert idx.shape == (1000,) and idx.max() < 1000


def test_unknown_resampler_is_named():
    with pytest.raises(ValueError, match="multinomial"):
        resample_indices(np.ones(3) / 3, "multinomial", np.random.default_rng(0))
