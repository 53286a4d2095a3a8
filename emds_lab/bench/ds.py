"""Cost of the EMDS model itself: one ``velocity(x, s)`` call and a batch of 10^5 points."""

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


def _time_per_call(fn, repeat: int) -> float:
    fn()
    t0 = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - t0) / repeat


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
        single = _time_per_call(lambda: ds.velocity(x, 0.3), repeat)
        single_h = _time_per_call(lambda: ds.velocity_at_h(x, 0.3), repeat)
        many = _time_per_call(lambda: ds.velocity(X, 0.3), 5)
        out[f"d{dim}"] = {
            "velocity_single_us": single * 1e6,
            "velocity_at_h_single_us": single_h * 1e6,
            "velocity_batch_s": many,
            "batch_points_per_s": batch / many,
        }
    return out
