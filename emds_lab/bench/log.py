"""Throughput of the MCAP run log: writing and reading back LoopState and FrameTransforms.

``run()`` writes LoopState messages (d = 3) and FrameTransforms messages (8 frames each, as
for an arm's links) to a temporary file with :class:`emds_lab.log.RunLogger` and the
builders of :mod:`emds_lab.log.foxglove` (protobuf Foxglove types, orjson), then reads the
file back with :func:`~emds_lab.log.read_run` (decoding every message). Times include
building the messages and encoding them, as in a real run.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from emds_lab.log import RunLogger, read_run
from emds_lab.log import foxglove as fg


def _loop_state(t: float, x: np.ndarray) -> dict:
    return {"t": t, "x": x, "xdot_des": -x, "s": np.array([0.5]), "h": 0.5,
            "attractor": np.zeros(3), "extra": {"kappa": 0.1, "phi": 0.2}}


def _transforms(t: float, p: np.ndarray) -> object:
    q = (0.0, 0.0, 0.0, 1.0)
    return fg.frame_transforms(fg.frame_transform(t, "world", f"link{i}", p[i], q)
                               for i in range(len(p)))


def _rate(n: int, seconds: float) -> float:
    return n / seconds if seconds > 0 else float("inf")


def _bench_topic(path: Path, n: int, kind: str, rng: np.random.Generator) -> dict:
    xs = rng.normal(size=(n, 3))
    ps = rng.normal(size=(n, 8, 3))
    start = time.perf_counter()
    with RunLogger(path) as log:
        for i in range(n):
            t = i * 1e-3
            if kind == "loop_state":
                log.write("/loop_state", "emds_lab.LoopState", _loop_state(t, xs[i]), t)
            else:
                log.write("/tf", "foxglove.FrameTransforms", _transforms(t, ps[i]), t)
    write_s = time.perf_counter() - start
    start = time.perf_counter()
    run_log = read_run(path)
    topic = "/loop_state" if kind == "loop_state" else "/tf"
    n_read = len(run_log.messages(topic))
    read_s = time.perf_counter() - start
    if n_read != n:
        raise RuntimeError(f"benchmark read back {n_read} of {n} {kind} messages from {path}")
    return {"write_s": write_s, "read_s": read_s, "bytes": path.stat().st_size}


def run(quick: bool = False) -> dict:
    """Measure log throughput (the best of ``repeats`` runs).

    Parameters
    ----------
    quick : bool
        Fewer messages (2,000 instead of 20,000) and one run instead of 3.

    Returns
    -------
    figures : dict
        ``loop_state_write_msgs_per_s``, ``loop_state_read_msgs_per_s``,
        ``loop_state_bytes_per_msg`` and the same for ``frame_transforms`` (8 frames per
        message); ``n_messages`` and ``repeats``.
    """
    n, repeats = (2_000, 1) if quick else (20_000, 3)
    out: dict = {"n_messages": n, "repeats": repeats}
    with tempfile.TemporaryDirectory(prefix="emds_bench_log_") as tmp:
        for kind in ("loop_state", "frame_transforms"):
            runs = [_bench_topic(Path(tmp) / f"{kind}_{rep}.mcap", n, kind,
                                 np.random.default_rng(rep)) for rep in range(repeats)]
            best = min(runs, key=lambda r: r["write_s"])
            out[f"{kind}_write_msgs_per_s"] = round(_rate(n, best["write_s"]))
            out[f"{kind}_read_msgs_per_s"] = round(_rate(n, best["read_s"]))
            out[f"{kind}_bytes_per_msg"] = round(best["bytes"] / n, 1)
    return out
