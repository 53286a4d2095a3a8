"""Property tests of the EMDS model: full rank, rotation, equilibrium, bounds, boundedness."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from emds_lab.ds import (
    EMDS,
    BumpLocality,
    ConstantActivation,
    GPActivation,
    LinearDS,
    LogisticActivation,
    Modulation,
    ProgrammedMap,
    SmoothStepActivation,
    TableActivation,
    rodrigues,
    rollout,
)

finite = st.floats(-3.0, 3.0, allow_nan=False)
unit = st.floats(0.0, 1.0)


@st.composite
def emds_configs(draw, dim=None):
    d = dim or draw(st.sampled_from([2, 3]))
    kmin = draw(st.floats(-0.95, 0.0))
    kmax = draw(st.floats(0.0, 5.0))
    k = draw(st.floats(0.05, 8.0))  # may exceed the clamp on purpose
    phi = draw(st.floats(-np.pi, np.pi))
    axis = np.array(draw(st.lists(finite, min_size=3, max_size=3)))
    if np.linalg.norm(axis) < 1e-3:
        axis = np.array([0.0, 0.0, 1.0])
    center = np.array(draw(st.lists(finite, min_size=d, max_size=d)))
    radius = draw(st.floats(0.2, 3.0))
    mapping = ProgrammedMap(
        d, phi, BumpLocality(center, radius), speed_factor=k, axis=axis if d == 3 else None
    )
    mod = Modulation(
        mapping, kappa_min=kmin, kappa_max=kmax, identity_radius=draw(st.sampled_from([0.0, 0.1]))
    )
    attractor = np.array(draw(st.lists(finite, min_size=d, max_size=d)))
    gain = draw(st.floats(0.1, 20.0))
    return EMDS(LinearDS(gain * np.eye(d), attractor), mod), kmin, kmax


@settings(max_examples=150, deadline=None)
@given(emds_configs(), st.lists(finite, min_size=3, max_size=3), unit)
def test_modulation_full_rank_with_orthogonal_rotation(cfg, x, h):
    ds, kmin, kmax = cfg
    x = np.array(x[: ds.dim])
    M = ds.modulation.matrix(x, h, ds.attractor)
    d = ds.dim
    det = np.linalg.det(M)
    assert det >= (1.0 + kmin) ** d * (1 - 1e-9)
    speed = det ** (1.0 / d)
    assert 1.0 + kmin - 1e-9 <= speed <= 1.0 + kmax + 1e-9
    R = M / speed
    np.testing.assert_allclose(R @ R.T, np.eye(d), atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(emds_configs(), unit)
def test_attractor_is_an_equilibrium_for_every_activation(cfg, h):
    ds, _, _ = cfg
    np.testing.assert_allclose(ds.velocity_at_h(ds.attractor, h), 0.0, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(emds_configs(dim=2), st.lists(finite, min_size=2, max_size=2))
def test_h_zero_is_the_original_dynamics_and_far_field_is_untouched(cfg, x):
    ds, _, _ = cfg
    x = np.array(x)
    np.testing.assert_allclose(ds.velocity_at_h(x, 0.0), ds.od(x), atol=1e-12)
    loc = ds.modulation.map.locality
    far = loc.center + np.array([loc.radius * 1.01, 0.0])
    np.testing.assert_allclose(ds.velocity_at_h(far, 1.0), ds.od(far), atol=1e-12)


def test_identity_ball_around_the_attractor():
    mod = Modulation(
        ProgrammedMap(2, 1.5, BumpLocality([0, 0], 2.0), speed_factor=3.0), identity_radius=0.2
    )
    ds = EMDS(LinearDS(np.eye(2), [0.1, 0.0]), mod)
    inside = np.array([[0.2, 0.05], [0.0, 0.1]])
    np.testing.assert_allclose(
        ds.modulation.matrix(inside, 1.0, ds.attractor),
        np.broadcast_to(np.eye(2), (2, 2, 2)),
        atol=1e-15,
    )
    outside = np.array([[0.7, 0.0]])
    assert not np.allclose(ds.modulation.matrix(outside, 1.0, ds.attractor), np.eye(2))


activations = [
    ConstantActivation(0.3),
    SmoothStepActivation(0.2, 0.8, 1.0, 0.0),
    SmoothStepActivation(0.2, 0.8, 0.0, 1.0),
    LogisticActivation(-1.0, 2.0, 0.1, 0.9),
    TableActivation([0.0, 0.5, 1.0], [0.0, 1.0, 0.2]),
    GPActivation(length_scale=0.3, noise_std=0.1).fit(
        np.linspace(0, 1, 9), np.r_[np.ones(5), np.zeros(4)]
    ),
]


@pytest.mark.parametrize("activation", activations, ids=lambda a: type(a).__name__)
@settings(max_examples=80, deadline=None)
@given(s=st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=1, max_size=20))
def test_every_activation_stays_in_unit_interval(activation, s):
    h = activation(np.array(s))
    assert np.all(h >= 0.0) and np.all(h <= 1.0)
    assert np.shape(h) == (len(s),) or len(s) == 1


def test_smoothstep_directions_and_table_interpolation():
    falling = SmoothStepActivation(0.0, 1.0, 1.0, 0.0)
    rising = SmoothStepActivation(0.0, 1.0, 0.0, 1.0)
    assert falling(0.0) == 1.0 and falling(1.0) == 0.0 and falling(0.5) == pytest.approx(0.5)
    assert rising(-1.0) == 0.0 and rising(2.0) == 1.0
    assert TableActivation([0, 1], [0.2, 0.6])(0.25) == pytest.approx(0.3)


def test_gp_activation_fits_samples_and_rebuilds_bit_identically():
    rng = np.random.default_rng(0)
    S = rng.uniform(0, 1, size=(40, 2))
    H = np.clip(1.0 - S[:, 0] + 0.05 * rng.normal(size=40), 0, 1)
    gp = GPActivation(length_scale=[0.3, 1.0], noise_std=0.05, optimize=True).fit(S, H)
    err = np.abs(gp(S) - H)
    assert err.mean() < 0.05
    params, arrays = gp.get_params_state()
    again = GPActivation.from_params_state(params, arrays)
    grid = rng.uniform(-1, 2, size=(200, 2))
    assert np.array_equal(gp(grid), again(grid))


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-4.0, 4.0), min_size=3, max_size=3))
def test_rodrigues_matches_scipy(v):
    np.testing.assert_allclose(
        rodrigues(np.array([v]))[0], Rotation.from_rotvec(v).as_matrix(), atol=1e-12
    )


@settings(max_examples=25, deadline=None)
@given(emds_configs(dim=2), st.lists(st.floats(-2, 2), min_size=2, max_size=2), unit)
def test_rollouts_stay_bounded(cfg, x0, h):
    """Outside the locality ball M = I and |x - x*| decreases, so rollouts stay within
    max(|x0 - x*|, ball reach) of the attractor."""
    ds, _, _ = cfg
    loc = ds.modulation.map.locality
    x0 = ds.attractor + np.array(x0)
    X = rollout(
        lambda t, x: ds.velocity_at_h(x, h), x0, dt=0.002 / max(1.0, ds.od.A[0, 0] / 5), n_steps=300
    )
    reach = np.linalg.norm(loc.center - ds.attractor) + loc.radius
    bound = max(np.linalg.norm(x0 - ds.attractor), reach)
    assert np.all(np.isfinite(X))
    assert np.linalg.norm(X - ds.attractor, axis=1).max() <= bound * (1 + 1e-6) + 1e-9


def test_batch_and_single_point_agree_and_shapes():
    ds = EMDS(
        LinearDS(np.eye(3), [0, 0, 0]),
        Modulation(ProgrammedMap(3, 1.0, BumpLocality([0, 0, 0], 1.0), 2.0, [0, 1, 0])),
        SmoothStepActivation(0, 1),
    )
    X = np.random.default_rng(1).normal(scale=0.5, size=(50, 3))
    V = ds.velocity(X, 0.4)
    assert V.shape == (50, 3)
    np.testing.assert_allclose(V[7], ds.velocity(X[7], 0.4))
    S = np.linspace(0, 1, 50)[:, None]
    np.testing.assert_allclose(ds.velocity(X, S)[10], ds.velocity(X[10], S[10]))


def test_bad_inputs_are_rejected_with_clear_errors():
    with pytest.raises(ValueError, match="kappa_min"):
        Modulation(ProgrammedMap(2, 0.5, BumpLocality([0, 0], 1.0)), kappa_min=-1.0)
    with pytest.raises(ValueError, match="positive definite"):
        LinearDS(-np.eye(2), [0, 0])
    ds = EMDS(LinearDS(np.eye(2), [0, 0]))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        ds.velocity_at_h([1.0, 0.0], 1.5)
    with pytest.raises(ValueError, match="dimension 2"):
        ds.velocity(np.zeros(3), 0.0)
