"""The approach map's one-point path equals its array path bit for bit."""

import numpy as np

from emds_lab.ds.approach import ApproachFromAboveMap


def test_one_point_path_is_bit_identical_to_the_array_path():
    rng = np.random.default_rng(0)
    amap = ApproachFromAboveMap(clearance=0.08, climb_band=0.03, descent_radius=0.01,
                                descent_band=0.02, radius=0.4, inner_radius=0.3)
    # every regime: on the axis, inside the descent ball, climbing, travelling, beyond radius
    points = np.concatenate([
        rng.uniform(-0.5, 0.5, (3000, 3)),
        rng.uniform(-0.03, 0.03, (2000, 3)),
        np.column_stack([rng.uniform(-1e-13, 1e-13, (200, 2)), rng.uniform(-0.2, 0.2, 200)]),
        [[0.0, 0.0, 0.0], [0.0, 0.0, 0.1], [0.35, 0.0, 0.05], [-0.0, 0.2, -0.1]],
    ])
    for x in points:
        X = x[None, :]
        rot, kappa = amap.evaluate(X)
        rot_ref, kappa_ref = amap.evaluate_batch(X)
        assert rot.shape == rot_ref.shape == (1, 3) and kappa.shape == (1,)
        assert rot.tobytes() == rot_ref.tobytes(), x  # signed zeros included
        assert kappa.tobytes() == kappa_ref.tobytes()
    # and the batch of many rows still takes the array path, row for row as before
    rot_all, _ = amap.evaluate(points)
    assert rot_all.shape == (len(points), 3)


def _array_parameters(modulation, X, h, attractor):
    """Modulation.parameters as it was before its one-point path (array operations only)."""
    from emds_lab.ds.locality import smoothstep

    Xm = X - attractor
    r = np.linalg.norm(X - attractor, axis=1)
    h = h * smoothstep(r / modulation.identity_radius - 1.0)
    rot, kappa = modulation.map.evaluate_batch(Xm)
    kappa = np.minimum(np.maximum(kappa, modulation.kappa_min), modulation.kappa_max)
    return 1.0 + h * kappa, h[:, None] * rot


def test_modulation_one_point_path_is_bit_identical_to_the_array_path():
    from emds_lab.experiments.exp1.components import approach_modulation

    rng = np.random.default_rng(1)
    modulation = approach_modulation()  # identity_radius 5 mm, relative to the attractor
    attractor = np.array([0.5, 0.1, 0.05])
    offsets = np.concatenate([rng.uniform(-0.5, 0.5, (3000, 3)),
                              rng.uniform(-0.012, 0.012, (2000, 3)), [[0.0, 0.0, 0.0]]])
    for offset, h in zip(offsets, rng.choice([0.0, 0.3, 0.7, 1.0], len(offsets))):
        X, H = (attractor + offset)[None, :], np.full(1, h)
        speed, rot = modulation.parameters(X, H, attractor)
        speed_ref, rot_ref = _array_parameters(modulation, X, H, attractor)
        assert speed.tobytes() == speed_ref.tobytes() and rot.tobytes() == rot_ref.tobytes()
