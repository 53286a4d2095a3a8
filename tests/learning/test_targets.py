import numpy as np

from emds_lab.ds import rodrigues, rotation_matrix_2d
from emds_lab.learning import reshaping_targets


def test_2d_targets_reproduce_the_demonstrated_velocity():
    rng = np.random.default_rng(0)
    F = rng.normal(size=(500, 2))
    phi = rng.uniform(-3.0, 3.0, 500)
    kappa = rng.uniform(-0.8, 4.0, 500)
    V = (1 + kappa)[:, None] * np.einsum("nij,nj->ni", rotation_matrix_2d(phi), F)
    tg = reshaping_targets(F, V, groups=np.arange(500))  # one point per group: no unwrapping
    assert tg.valid.all()
    # Each group may sit on another branch (a common one is chosen): compare modulo 2 pi.
    np.testing.assert_allclose(np.angle(np.exp(1j * (tg.rotation - phi))), 0.0, atol=1e-10)
    np.testing.assert_allclose(tg.kappa, kappa, atol=1e-10)


def test_2d_angles_are_unwrapped_along_each_demonstration():
    phi = np.linspace(2.5, 4.0, 30)  # crosses pi: the raw atan2 jumps to -pi
    F = np.tile([1.0, 0.0], (60, 1))
    V = np.column_stack([np.cos(np.r_[phi, phi]), np.sin(np.r_[phi, phi])])
    groups = np.repeat([0, 1], 30)
    tg = reshaping_targets(F, V, groups)
    # continuous, and both demonstrations on one branch (a common multiple of 2 pi)
    shift = tg.rotation - np.r_[phi, phi]
    np.testing.assert_allclose(shift, shift[0], atol=1e-12)
    assert abs(shift[0] / (2 * np.pi) - round(shift[0] / (2 * np.pi))) < 1e-12
    assert np.max(np.abs(np.diff(tg.rotation[:30]))) < 0.1


def test_3d_targets_regular_parallel_antiparallel_and_tiny():
    rng = np.random.default_rng(1)
    F = rng.normal(size=(300, 3))
    V = rng.normal(size=(300, 3)) * rng.uniform(0.1, 3, (300, 1))
    F[0], V[0] = [1.0, 2.0, 3.0], [2.0, 4.0, 6.0]  # parallel
    F[1], V[1] = [1.0, 2.0, 3.0], [-1.0, -2.0, -3.0]  # antiparallel, first of its group
    F[2], V[2] = [0.0, 0.0, 1e-9], [1.0, 0.0, 0.0]  # |f| tiny
    groups = np.arange(300)
    tg = reshaping_targets(F, V, groups, min_speed=1e-6)
    assert not tg.valid[2] and tg.valid[[0, 1, 3]].all()
    ok = tg.valid
    Fh = F[ok] / np.linalg.norm(F[ok], axis=1, keepdims=True)
    Vh = V[ok] / np.linalg.norm(V[ok], axis=1, keepdims=True)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", rodrigues(tg.rotation[ok]), Fh), Vh,
                               atol=1e-9)
    np.testing.assert_allclose(tg.kappa[ok], np.linalg.norm(V[ok], axis=1)
                               / np.linalg.norm(F[ok], axis=1) - 1, atol=1e-12)
    np.testing.assert_array_equal(tg.rotation[0], 0.0)
    assert np.isclose(np.linalg.norm(tg.rotation[1]), np.pi)
    assert abs(tg.rotation[1] @ F[1]) < 1e-9  # the axis is orthogonal to f


def test_3d_antiparallel_keeps_the_previous_axis():
    f = np.array([1.0, 0.0, 0.0])
    # Rotation about z growing to pi along one demonstration.
    angles = np.r_[np.linspace(2.8, 3.1, 5), np.pi]
    V = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(6)])
    V[-1] = [-1.0, 0.0, 0.0]
    tg = reshaping_targets(np.tile(f, (6, 1)), V, np.zeros(6, int))
    np.testing.assert_allclose(tg.rotation[-1], [0.0, 0.0, np.pi], atol=1e-12)
