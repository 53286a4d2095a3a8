"""Throughput of the MCAP run log: messages per second written and read.

``run()`` writes LoopState messages (d = 3) and FrameTransforms messages (8
frames each, as for an arm's links) to a temporary file with the default
:class:`~emds_lab.log.RunLogger` settings, then reads the file back with
:func:`~emds_lab.log.read_run` (decoding every message). Times include
building the message dicts and JSON encoding, as in a real run.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from emds_lab.log import RunLogger, read_run
from emds_lab.log.foxglove import frame_transform, frame_transforms


def _loop_state(t: float, x: np.ndarray) -> dict:
    return {"t": t, "x": x, "xdot_des": -x, "s": np.array([0.5]), "h": 0.5,
            "attractor": np.zeros(3), "extra": {"kappa": 0.1, "phi": 0.2}}


def _transforms(t: float, p: np.ndarray) -> dict:
    q = (0.0, 0.0, 0.0, 1.0)
    return frame_transforms(frame_transform(t, "world", f"link{i}", p[i], q) for i in range(len(p)))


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
    return {f"{kind}_write_msgs_per_s": round(_rate(n, write_s)),
            f"{kind}_read_msgs_per_s": round(_rate(n, read_s)),
            f"{kind}_bytes_per_msg": round(path.stat().st_size / n, 1)}


def run(quick: bool = False) -> dict:
    """Measure log throughput.

    Parameters
    ----------
    quick : bool
        Fewer messages (for CI smoke runs).

    Returns
    -------
    figures : dict
        ``loop_state_write_msgs_per_s``, ``loop_state_read_msgs_per_s``,
        ``loop_state_bytes_per_msg`` and the same for ``frame_transforms``
        (8 frames per message), plus ``n_messages``.
    """
    n = 2_000 if quick else 50_000
    rng = np.random.default_rng(0)
    out: dict = {"n_messages": n}
    with tempfile.TemporaryDirectory(prefix="emds_bench_log_") as tmp:
        for kind in ("loop_state", "frame_transforms"):
            out.update(_bench_topic(Path(tmp) / f"{kind}.mcap", n, kind, rng))
    return out
