"""emds_lab.vec: the same bits as the numpy calls it replaces on the per-step path."""

import math

import numpy as np

from emds_lab.ds._arrays import as_activation
from emds_lab.vec import all_finite, norm


def test_norm_equals_numpy_bit_for_bit():
    rng = np.random.default_rng(0)
    for scale in (1e-6, 1e-3, 1.0, 1e3):
        for n in (2, 3, 7, 13):
            for _ in range(2000):
                v = rng.normal(size=n) * scale
                assert norm(v) == float(np.linalg.norm(v))
                assert norm(v[:2]) == float(np.linalg.norm(v[:2]))  # views too


def test_all_finite_equals_numpy():
    for v in ([0.0, 1.0, -2.0], [math.nan, 0.0, 0.0], [0.0, math.inf, 0.0], [0.0, 0.0, -math.inf]):
        a = np.array(v)
        assert all_finite(a) == bool(np.all(np.isfinite(a)))


def test_one_point_norm_of_the_modulation_matches_numpy_axis_1():
    # Modulation.effective_activation sums the squares of one point in numpy's order
    from emds_lab.ds.maps import IdentityMap
    from emds_lab.ds.modulation import Modulation

    rng = np.random.default_rng(1)
    for dim in (2, 3):
        mod = Modulation(IdentityMap(dim), identity_radius=0.05)
        for _ in range(2000):
            X, a = rng.normal(size=(1, dim)) * 0.1, rng.normal(size=dim) * 0.1
            h = np.array([rng.uniform()])
            one = mod.effective_activation(X, h, a)
            both = mod.effective_activation(np.vstack([X, X]), np.repeat(h, 2), a)
            assert one.shape == (1,) and one[0] == both[0]


def test_activation_of_one_point_is_an_array_of_one():
    assert as_activation(0.25, 1).tolist() == [0.25]
    assert as_activation(0.25, 3).tolist() == [0.25] * 3
