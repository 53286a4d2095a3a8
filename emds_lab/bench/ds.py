"""Cost of the EMDS model itself: one ``velocity(x, s)`` call and a batch of 10^5 points.

``d2`` and ``d3``: a linear DS modulated by a programmed map (rotation and speed factor in a
bump around the origin) in 2-D and 3-D, ``velocity`` and ``velocity_at_h`` of one point
(microseconds per call) and ``velocity`` of a batch (seconds, points per second).
``exp1_approach``: ``velocity_at_h`` of one point with Experiment 1's modulation.
"""

from __future__ import annotations

import time

import numpy as np

from emds_lab.ds import (
    EMDS,
    BumpLocality,
    LinearDS,
    Modulation,
    ProgrammedMap,
    SmoothStepActivation,
)


def time_per_call(fn, repeat: int, clock=time.perf_counter) -> float:
    """Seconds per call of ``fn`` (one warm-up call, then ``repeat`` timed ones) on
    ``clock`` (wall time by default; ``time.process_time`` for CPU time)."""
    fn()
    t0 = clock()
    for _ in range(repeat):
        fn()
    return (clock() - t0) / repeat


def _model(dim: int) -> EMDS:
    axis = [0.0, 1.0, 0.0] if dim == 3 else None
    mod = Modulation(ProgrammedMap(dim, np.deg2rad(81), BumpLocality(np.zeros(dim), 1.5),
                                   speed_factor=2.0, axis=axis))
    return EMDS(LinearDS(10 * np.eye(dim), np.zeros(dim)), mod, SmoothStepActivation(0, 1))


def run(quick: bool = False) -> dict:
    """The ``ds`` benchmark of ``emds-lab-bench`` (JSON figures); ``quick``: 200 calls per
    figure and a batch of 10^4 points instead of 2,000 and 10^5."""
    rng = np.random.default_rng(0)
    repeat, batch = (2000, 10**5) if not quick else (200, 10**4)
    out: dict = {"batch_points": batch}
    for dim in (2, 3):
        ds = _model(dim)
        x = rng.normal(size=dim)
        X = rng.normal(size=(batch, dim))
        many = time_per_call(lambda: ds.velocity(X, 0.3), 5)
        out[f"d{dim}"] = {
            "velocity_single_us": time_per_call(lambda: ds.velocity(x, 0.3), repeat) * 1e6,
            "velocity_at_h_single_us": time_per_call(
                lambda: ds.velocity_at_h(x, 0.3), repeat) * 1e6,
            "velocity_batch_s": many,
            "batch_points_per_s": batch / many}
    out["exp1_approach"] = _exp1_approach(repeat)
    return out


def _exp1_approach(repeat: int) -> dict:
    """``velocity_at_h`` of one point with Experiment 1's modulation (the approach map,
    5-mm identity ball, relative to the attractor): the least of 5 timings."""
    from emds_lab.ds.approach import ApproachFromAboveMap

    amap = ApproachFromAboveMap(clearance=0.08, climb_band=0.03, descent_radius=0.01,
                                descent_band=0.02, radius=0.4, inner_radius=0.3)
    ds = EMDS(LinearDS(2.0 * np.eye(3), np.array([0.5, 0.1, 0.05]), max_speed=0.3),
              Modulation(amap, identity_radius=0.005, relative_to_attractor=True))
    x = np.array([0.3, 0.2, 0.2])
    best = min(time_per_call(lambda: ds.velocity_at_h(x, 0.7), repeat) for _ in range(5))
    return {"velocity_at_h_single_us": round(best * 1e6, 2)}
