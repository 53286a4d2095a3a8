"""Cost of the EMDS model itself: one ``velocity(x, s)`` call and a batch of 10^5 points.

Each figure is measured for the fast path (``velocity``, ``velocity_at_h``: M applied to
f(x) without building it, float arithmetic for one point) and, in the same process, for
the general path it replaced (``velocity_general``, ``velocity_at_h_general``: build M,
then multiply); ``*_speedup`` is general time / fast time.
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
    rng = np.random.default_rng(0)
    repeat, batch = (2000, 10**5) if not quick else (200, 10**4)
    out: dict = {"batch_points": batch}
    for dim in (2, 3):
        ds = _model(dim)
        x = rng.normal(size=dim)
        X = rng.normal(size=(batch, dim))
        fig: dict = {}
        for label, velocity, velocity_at_h in (
            ("", ds.velocity, ds.velocity_at_h),
            ("general_", ds.velocity_general, ds.velocity_at_h_general),
        ):
            fig[f"{label}velocity_single_us"] = time_per_call(
                lambda: velocity(x, 0.3), repeat) * 1e6
            fig[f"{label}velocity_at_h_single_us"] = time_per_call(
                lambda: velocity_at_h(x, 0.3), repeat) * 1e6
            many = time_per_call(lambda: velocity(X, 0.3), 5)
            fig[f"{label}velocity_batch_s"] = many
            fig[f"{label}batch_points_per_s"] = batch / many
        for key in ("velocity_single_us", "velocity_at_h_single_us", "velocity_batch_s"):
            fig[f"{key}_speedup"] = fig[f"general_{key}"] / fig[key]
        out[f"d{dim}"] = fig
    out["exp1_approach"] = _exp1_approach(repeat)
    return out


def _exp1_approach(repeat: int) -> dict:
    """``velocity_at_h`` of one point with Experiment 1's modulation (the approach map,
    5-mm identity ball, relative to the attractor): the one-point float paths against the
    array paths they replaced (:func:`emds_lab.bench.trial.previous_step_paths`),
    alternating in this process; the two give the same bits (checked here)."""
    from emds_lab.bench.trial import previous_step_paths
    from emds_lab.ds.approach import ApproachFromAboveMap

    amap = ApproachFromAboveMap(clearance=0.08, climb_band=0.03, descent_radius=0.01,
                                descent_band=0.02, radius=0.4, inner_radius=0.3)
    ds = EMDS(LinearDS(2.0 * np.eye(3), np.array([0.5, 0.1, 0.05]), max_speed=0.3),
              Modulation(amap, identity_radius=0.005, relative_to_attractor=True))
    x = np.array([0.3, 0.2, 0.2])
    now_v = ds.velocity_at_h(x, 0.7)
    with previous_step_paths():
        previous_v = ds.velocity_at_h(x, 0.7)
    times: dict[str, list[float]] = {"now": [], "previous": []}
    for _ in range(5):
        times["now"].append(time_per_call(lambda: ds.velocity_at_h(x, 0.7), repeat))
        with previous_step_paths():
            times["previous"].append(time_per_call(lambda: ds.velocity_at_h(x, 0.7), repeat))
    now, previous = min(times["now"]) * 1e6, min(times["previous"]) * 1e6
    return {"velocity_at_h_single_us": round(now, 2),
            "previous_velocity_at_h_single_us": round(previous, 2),
            "speedup": round(previous / now, 2),
            "bit_identical": now_v.tobytes() == previous_v.tobytes()}
