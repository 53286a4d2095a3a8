"""The fast EMDS path (M applied without being built, floats for one point) equals the
general path (build M, multiply) and the formulas it replaced, to 1e-12."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from emds_lab.ds import (
    EMDS,
    BumpLocality,
    LinearDS,
    Modulation,
    ProgrammedMap,
    SmoothStepActivation,
    rodrigues,
    rotation_matrix_2d,
)
from emds_lab.ds.rotations import rotate_2d, rotate_rodrigues

from .test_properties import emds_configs, finite, unit

TOL = {"rtol": 1e-12, "atol": 1e-12}


def bump_before(loc: BumpLocality, X: np.ndarray) -> np.ndarray:
    """BumpLocality.__call__ as it was written before the fast path (boolean indexing)."""
    r = np.sqrt(np.sum((np.asarray(X, dtype=float) - loc.center) ** 2, axis=1))
    q2 = (np.maximum(r - loc.inner_radius, 0.0) / (loc.radius - loc.inner_radius)) ** 2
    inside = q2 < 1.0
    out = np.zeros(r.shape)
    out[inside] = np.exp(1.0 - 1.0 / (1.0 - q2[inside]))
    return out


def smoothstep_activation_before(act: SmoothStepActivation, s: np.ndarray) -> np.ndarray:
    t = np.clip((s - act.s0) / (act.s1 - act.s0), 0.0, 1.0)
    return np.clip(act.h0 + (act.h1 - act.h0) * (t * t * (3.0 - 2.0 * t)), 0.0, 1.0)


points = st.lists(st.lists(finite, min_size=3, max_size=3), min_size=1, max_size=6)


@settings(max_examples=200, deadline=None)
@given(emds_configs(), points, st.lists(unit, min_size=6, max_size=6))
def test_fast_velocity_equals_general_path(cfg, xs, hs):
    ds, _, _ = cfg
    X = np.array(xs)[:, : ds.dim]
    H = np.array(hs[: len(X)])
    np.testing.assert_allclose(ds.velocity_at_h(X, H), ds.velocity_at_h_general(X, H), **TOL)
    for x, h in zip(X, H):  # the one-point branches
        np.testing.assert_allclose(ds.velocity_at_h(x, float(h)),
                                   ds.velocity_at_h_general(x, float(h)), **TOL)
        M = ds.modulation.matrix(x, float(h), ds.attractor)
        np.testing.assert_allclose(ds.velocity_at_h(x, float(h)), M @ ds.od(x), **TOL)


@settings(max_examples=100, deadline=None)
@given(emds_configs(), points, st.floats(-0.5, 1.5), st.floats(0.05, 2.0))
def test_fast_velocity_with_signal_equals_general_path(cfg, xs, s, width):
    ds, _, _ = cfg
    ds.activation = SmoothStepActivation(0.2, 0.2 + width)
    X = np.array(xs)[:, : ds.dim]
    np.testing.assert_allclose(ds.velocity(X, s), ds.velocity_general(X, s), **TOL)
    np.testing.assert_allclose(ds.velocity(X[0], s), ds.velocity_general(X[0], s), **TOL)
    S = np.linspace(-0.5, 1.5, len(X))[:, None]
    np.testing.assert_allclose(ds.velocity(X, S), ds.velocity_general(X, S), **TOL)


@settings(max_examples=200, deadline=None)
@given(points, st.lists(finite, min_size=3, max_size=3), st.floats(0.2, 3.0),
       st.floats(0.0, 0.99))
def test_bump_locality_equals_the_formula_it_replaced(xs, center, radius, plateau):
    for d in (2, 3):
        loc = BumpLocality(np.array(center[:d]), radius, plateau * radius)
        X = np.array(xs)[:, :d]
        np.testing.assert_allclose(loc(X), bump_before(loc, X), **TOL)
        np.testing.assert_allclose(loc(X[:1]), bump_before(loc, X[:1]), **TOL)


@settings(max_examples=200, deadline=None)
@given(st.floats(-2.0, 3.0), st.floats(-1.0, 1.0), st.floats(0.01, 2.0), unit, unit)
def test_smoothstep_activation_float_path_equals_array_path(s, s0, width, h0, h1):
    act = SmoothStepActivation(s0, s0 + width, h0, h1)
    expected = smoothstep_activation_before(act, np.array([s]))[0]
    assert abs(act(s) - expected) <= 1e-12
    np.testing.assert_allclose(act(np.array([[s], [s]])), [expected, expected], **TOL)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.lists(st.floats(-4.0, 4.0), min_size=6, max_size=6), min_size=1,
                max_size=5))
def test_rotating_vectors_equals_rotation_matrices(rows):
    A = np.array(rows)
    for n in (1, len(A)):
        k, v = A[:n, :3], A[:n, 3:]
        np.testing.assert_allclose(rotate_rodrigues(k, v),
                                   np.einsum("nij,nj->ni", rodrigues(k), v), **TOL)
        angle, v2 = A[:n, 0], A[:n, 1:3]
        np.testing.assert_allclose(rotate_2d(angle, v2),
                                   np.einsum("nij,nj->ni", rotation_matrix_2d(angle), v2), **TOL)


def test_small_rotation_branch_agrees():
    """Below 1e-4 rad both paths switch to the Taylor coefficients."""
    for scale in (0.0, 1e-9, 5e-5, 2e-4):
        ds = EMDS(LinearDS(np.eye(3), np.zeros(3)),
                  Modulation(ProgrammedMap(3, scale, BumpLocality(np.zeros(3), 2.0), 1.5,
                                           axis=[1.0, 2.0, 3.0])))
        x = np.array([0.1, -0.2, 0.3])
        np.testing.assert_allclose(ds.velocity_at_h(x, 1.0), ds.velocity_at_h_general(x, 1.0),
                                   **TOL)
