"""Throughput of the MCAP run log, the Foxglove SDK writer next to the legacy JSON one.

``run()`` writes LoopState messages (d = 3) and FrameTransforms messages (8
frames each, as for an arm's links) to a temporary file with each writer's
default settings, then reads the file back with :func:`~emds_lab.log.read_run`
(decoding every message). Times include building the messages and encoding
them, as in a real run. ``sdk``: :class:`emds_lab.log.RunLogger` with the
builders of :mod:`emds_lab.log.foxglove` (protobuf Foxglove types, orjson);
``legacy_json``: the writer and builders of :mod:`emds_lab.log.legacy` (all
JSON, mcap's Python writer), run in the same process, alternately.

:func:`legacy_logging` switches whole runs to the legacy path (for the trial
benchmark, and for tests that need a log in the old format).
"""

from __future__ import annotations

import importlib
import pkgutil
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import ModuleType

import numpy as np

from emds_lab.log import RunLogger, read_run
from emds_lab.log import foxglove as sdk_builders
from emds_lab.log.legacy import json_builders, json_writer

WRITERS: dict[str, tuple[type, ModuleType]] = {
    "sdk": (RunLogger, sdk_builders),
    "legacy_json": (json_writer.RunLogger, json_builders),
}


def _import_task_modules() -> None:
    """Import every task and experiment module, so that all their ``fg`` can be swapped."""
    for package_name in ("emds_lab.tasks", "emds_lab.experiments"):
        try:
            package = importlib.import_module(package_name)
        except ModuleNotFoundError:
            continue
        for info in pkgutil.walk_packages(package.__path__, prefix=f"{package_name}."):
            importlib.import_module(info.name)


@contextmanager
def legacy_logging() -> Iterator[None]:
    """Runs inside write their logs the old way: legacy JSON builders and writer.

    Swaps the runner's ``RunLogger`` and ``MCAPLogHandler`` and every loaded
    module's ``fg`` (the scene builders of the task modules) for the legacy
    ones, and restores them on exit. Not thread-safe: for benchmarks and tests.
    """
    from emds_lab.tasks import runner

    _import_task_modules()
    swapped: list[tuple[ModuleType, str, object]] = []

    def swap(module: ModuleType, name: str, value: object) -> None:
        swapped.append((module, name, getattr(module, name)))
        setattr(module, name, value)

    try:
        swap(runner, "RunLogger", json_writer.RunLogger)
        swap(runner, "MCAPLogHandler", json_writer.MCAPLogHandler)
        for module in list(sys.modules.values()):
            if getattr(module, "fg", None) is sdk_builders:
                swap(module, "fg", json_builders)
        yield
    finally:
        for module, name, value in reversed(swapped):
            setattr(module, name, value)


def _loop_state(t: float, x: np.ndarray) -> dict:
    return {"t": t, "x": x, "xdot_des": -x, "s": np.array([0.5]), "h": 0.5,
            "attractor": np.zeros(3), "extra": {"kappa": 0.1, "phi": 0.2}}


def _transforms(fx: ModuleType, t: float, p: np.ndarray) -> object:
    q = (0.0, 0.0, 0.0, 1.0)
    return fx.frame_transforms(fx.frame_transform(t, "world", f"link{i}", p[i], q)
                               for i in range(len(p)))


def _rate(n: int, seconds: float) -> float:
    return n / seconds if seconds > 0 else float("inf")


def _bench_topic(path: Path, n: int, kind: str, writer: str, rng: np.random.Generator) -> dict:
    logger_cls, fx = WRITERS[writer]
    xs = rng.normal(size=(n, 3))
    ps = rng.normal(size=(n, 8, 3))
    start = time.perf_counter()
    with logger_cls(path) as log:
        for i in range(n):
            t = i * 1e-3
            if kind == "loop_state":
                log.write("/loop_state", "emds_lab.LoopState", _loop_state(t, xs[i]), t)
            else:
                log.write("/tf", "foxglove.FrameTransforms", _transforms(fx, t, ps[i]), t)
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
    """Measure log throughput of both writers (the best of ``repeats`` alternating runs).

    Parameters
    ----------
    quick : bool
        Fewer messages (for CI smoke runs).

    Returns
    -------
    figures : dict
        Per writer (``sdk``, ``legacy_json``): ``loop_state_write_msgs_per_s``,
        ``loop_state_read_msgs_per_s``, ``loop_state_bytes_per_msg`` and the same
        for ``frame_transforms`` (8 frames per message); ``speedup_sdk_vs_legacy``:
        the write-rate ratios; ``n_messages``.
    """
    n, repeats = (2_000, 1) if quick else (20_000, 3)
    out: dict = {"n_messages": n, "repeats": repeats}
    best: dict[tuple[str, str], dict] = {}
    with tempfile.TemporaryDirectory(prefix="emds_bench_log_") as tmp:
        for rep in range(repeats):
            for kind in ("loop_state", "frame_transforms"):
                for writer in WRITERS:
                    rng = np.random.default_rng(rep)
                    got = _bench_topic(Path(tmp) / f"{kind}_{writer}.mcap", n, kind, writer, rng)
                    old = best.get((writer, kind))
                    if old is None or got["write_s"] < old["write_s"]:
                        best[(writer, kind)] = got
    for writer in WRITERS:
        figures = {}
        for kind in ("loop_state", "frame_transforms"):
            b = best[(writer, kind)]
            figures[f"{kind}_write_msgs_per_s"] = round(_rate(n, b["write_s"]))
            figures[f"{kind}_read_msgs_per_s"] = round(_rate(n, b["read_s"]))
            figures[f"{kind}_bytes_per_msg"] = round(b["bytes"] / n, 1)
        out[writer] = figures
    out["speedup_sdk_vs_legacy"] = {
        kind: round(best[("legacy_json", kind)]["write_s"] / best[("sdk", kind)]["write_s"], 2)
        for kind in ("loop_state", "frame_transforms")}
    return out
