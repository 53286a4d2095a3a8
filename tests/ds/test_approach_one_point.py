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
