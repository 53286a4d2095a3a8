"""The approach-from-above map: M full rank, the attractor the only equilibrium, locality,
and the LMDS flow climbs over the attractor before descending onto it."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from emds_lab.ds import EMDS, LinearDS
from emds_lab.ds.approach import ApproachFromAboveMap
from emds_lab.experiments.exp1.components import approach_modulation

ATTRACTOR = np.array([0.6, 0.0, 0.77])


def _ds() -> EMDS:
    return EMDS(LinearDS(2.0 * np.eye(3), ATTRACTOR.copy()), approach_modulation())


coords = st.floats(-0.5, 0.5, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(coords, coords, coords, st.floats(0.0, 1.0))
def test_modulation_is_full_rank_and_keeps_the_equilibrium(dx, dy, dz, h):
    ds = _ds()
    x = ATTRACTOR + np.array([dx, dy, dz])
    M = ds.modulation.matrix(x, h, ds.attractor)
    assert np.linalg.det(M) > 0.99  # a rotation: det = 1 (kappa = 0)
    assert np.allclose(M @ M.T, np.eye(3), atol=1e-9)
    v = ds.velocity_at_h(x, h)
    r = np.linalg.norm(x - ATTRACTOR)
    if r > 1e-6:  # no equilibrium but the attractor: |M f| = |f| = A r
        assert np.isclose(np.linalg.norm(v), 2.0 * r, rtol=1e-9)
    assert np.allclose(ds.velocity_at_h(ATTRACTOR, h), 0.0)


def test_map_is_identity_beyond_its_radius_and_above_the_attractor():
    m = ApproachFromAboveMap(radius=0.4, inner_radius=0.3)
    far = np.array([[0.45, 0.0, 0.0], [0.0, -0.5, 0.1]])
    assert np.allclose(m.rotation(far), 0.0)
    above = np.array([[0.0, 0.0, 0.1], [0.005, 0.0, 0.05]])  # within descent_radius
    assert np.allclose(m.rotation(above), 0.0)
    low_side = np.array([[-0.2, 0.0, 0.0]])
    # turns the reaching direction (+x) straight up: the rotation vector is 90 deg about -y
    assert np.allclose(m.rotation(low_side), [[0.0, -np.pi / 2, 0.0]], atol=1e-9)


def test_lmds_flow_climbs_travels_and_descends():
    ds = _ds()
    x = ATTRACTOR + np.array([-0.15, -0.25, 0.0])
    xs = [x]
    for _ in range(2500):  # 25 s at 10 ms, speed capped at 7 cm/s like the controller
        v = ds.velocity_at_h(x, 1.0)
        n = np.linalg.norm(v)
        x = x + 0.01 * (v if n <= 0.07 else v * 0.07 / n)
        xs.append(x)
    xs = np.array(xs) - ATTRACTOR
    rho, z = np.hypot(xs[:, 0], xs[:, 1]), xs[:, 2]
    assert np.linalg.norm(xs[-1]) < 1e-3  # converges
    first_close = np.flatnonzero(rho < 0.03)[0]
    assert z[first_close] > 0.06  # above the object when horizontally close
    assert z[:first_close].min() > -1e-6  # never dips below the grasp height on the way
    # with h = 0 the same start goes straight (level) to the attractor
    x = ATTRACTOR + np.array([-0.15, -0.25, 0.0])
    assert abs(ds.velocity_at_h(x, 0.0)[2]) < 1e-12
