"""Speed of one Experiment 1 trial: the whole closed loop with MCAP logging on.

Runs ``task=search_grasp`` (EMDS, cylinder, seed 0; 30 s of plant time, quick: 5 s) through
:func:`emds_lab.tasks.runner.run_task` into a temporary directory and reports the wall time,
the real-time factor (plant seconds per wall second) and the split: physics (the plant's
``step``), filter (the estimator's ``update``), logging (``RunLogger.write`` and the task's
scene), and the rest (observe, DS, signal, metrics). Fig. 7 is not drawn (``task.plot=false``):
plotting is not part of the loop. The physics step is compared at ``world.dt`` = 3.3 ms (the
task's default), 2.5 ms and 1 ms.

Logging overhead: the same trial with logging on (``default``) and off (``no_log``), run
alternately ``repeats`` times in this process; each figure is the median over the repeats,
and ``log_overhead`` is (wall - no-log wall) / no-log wall, and the same for the process CPU
time (``cpu_s``, all threads; steadier than wall time on a shared machine).
"""

from __future__ import annotations

import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from statistics import median
from typing import Any, Callable

import emds_lab.experiments  # noqa: F401  (registers the experiments' config schemas)
from emds_lab.paths import CONF_DIR


class _Timer:
    """Wall and thread-CPU seconds per label (the CPU split is steadier on a loaded machine)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self.cpu_seconds: dict[str, float] = {}

    def wrap(self, label: str, fn: Callable) -> Callable:
        def timed(*args: Any, **kwargs: Any) -> Any:
            start, cpu_start = time.perf_counter(), time.thread_time()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[label] = self.seconds.get(label, 0.0) + time.perf_counter() - start
                self.cpu_seconds[label] = (self.cpu_seconds.get(label, 0.0)
                                           + time.thread_time() - cpu_start)
        return timed


@contextmanager
def _instrumented(timer: _Timer):
    """Time plant.step, estimator.update and the log writes of every trial built inside."""
    from emds_lab.experiments.exp1.search_grasp import SearchGraspTask
    from emds_lab.log.writer import RunLogger

    build, scene = SearchGraspTask.build, SearchGraspTask.log_scene
    writes = {(RunLogger, name): getattr(RunLogger, name) for name in ("write", "write_many")}

    def timed_build(self, cfg, rng):
        parts = build(self, cfg, rng)
        parts.plant.step = timer.wrap("physics", parts.plant.step)
        parts.estimator.update = timer.wrap("filter", parts.estimator.update)
        return parts

    in_scene, in_write = [False], [False]

    def state_writer(write: Callable) -> Callable:
        timed_write = timer.wrap("log_state", write)

        def state_write(self, *args, **kwargs):  # writes outside log_scene: the loop state
            if in_scene[0] or in_write[0]:  # in a scene, or inside a timed write_many
                return write(self, *args, **kwargs)
            in_write[0] = True
            try:
                return timed_write(self, *args, **kwargs)
            finally:
                in_write[0] = False
        return state_write

    timed_scene = timer.wrap("log_scene", scene)

    def scene_with_writes(self, *args, **kwargs):
        in_scene[0] = True
        try:
            return timed_scene(self, *args, **kwargs)
        finally:
            in_scene[0] = False

    SearchGraspTask.build = timed_build
    for (cls, name), write in writes.items():
        setattr(cls, name, state_writer(write))
    SearchGraspTask.log_scene = scene_with_writes
    try:
        yield
    finally:
        SearchGraspTask.build, SearchGraspTask.log_scene = build, scene
        for (cls, name), write in writes.items():
            setattr(cls, name, write)


def compose_trial(overrides: list[str], log: bool = True):
    """The config of one ``task=search_grasp`` trial (no plot) with ``overrides``."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=["task=search_grasp", "task.plot=false",
                                            f"log.enabled={str(log).lower()}"] + overrides)


def one_trial(overrides: list[str], log: bool = True) -> dict[str, float]:
    """Wall time and split of one trial composed with ``overrides`` (seconds; CPU figures
    are the main thread's, ``cpu_s`` the whole process's)."""
    from emds_lab.tasks.runner import run_task

    cfg = compose_trial(overrides, log)
    timer = _Timer()
    with tempfile.TemporaryDirectory() as tmp, _instrumented(timer):
        start, cpu_start = time.perf_counter(), time.process_time()
        thread_start = time.thread_time()
        result = run_task(cfg, Path(tmp))
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
        thread_cpu = time.thread_time() - thread_start
        mcap_bytes = (Path(tmp) / "run.mcap").stat().st_size if log else 0
    plant_s = float(result.trajectory.t[-1])
    split = {k: round(v, 3) for k, v in timer.seconds.items()}
    logging_s = split.get("log_state", 0.0) + split.get("log_scene", 0.0)
    cpu_split = {k: round(v, 3) for k, v in timer.cpu_seconds.items()}
    cpu_logging = cpu_split.get("log_state", 0.0) + cpu_split.get("log_scene", 0.0)
    cpu_figures = {"main_thread_cpu_s": round(thread_cpu, 3),
                   "physics_cpu_s": cpu_split.get("physics", 0.0),
                   "filter_cpu_s": cpu_split.get("filter", 0.0),
                   "logging_cpu_s": round(cpu_logging, 3),
                   "other_cpu_s": round(thread_cpu - cpu_split.get("physics", 0.0)
                                        - cpu_split.get("filter", 0.0) - cpu_logging, 3)}
    return {"wall_s": round(wall, 3), "cpu_s": round(cpu, 3), "plant_s": round(plant_s, 2),
            "real_time_factor": round(plant_s / wall, 2),
            "physics_s": split.get("physics", 0.0), "filter_s": split.get("filter", 0.0),
            "logging_s": round(logging_s, 3), "log_state_s": split.get("log_state", 0.0),
            "log_scene_s": split.get("log_scene", 0.0),
            "other_s": round(wall - split.get("physics", 0.0) - split.get("filter", 0.0)
                             - logging_s, 3),
            "mcap_kb": round(mcap_bytes / 1024), "time_to_reach": result.metrics["time_to_reach"],
            **cpu_figures}


def _median(trials: list[dict[str, float]]) -> dict[str, float]:
    """Median of every figure over repeated trials (round-trip: same keys)."""
    return {k: round(median(t[k] for t in trials), 3) if isinstance(trials[0][k], float)
            else trials[0][k] for k in trials[0]}


#: The shipped trial (``default``: the distance-field measurement model, 300 Hz physics) and
#: the variants :func:`filter_and_physics` times beside it.
VARIANTS = {
    "default": [],
    "live": ["estimator.measurement=live"],  # live clone queries
    "400hz": ["plant.world.dt=0.0025"],  # 400 Hz physics
}


def filter_and_physics(base: list[str], repeats: int) -> dict[str, Any]:
    """The shipped trial against the variants of :data:`VARIANTS`: the measurement model
    ``live`` (at the shipped 300 Hz) and 400 Hz physics.

    A 1-s warm-up of each first (imports, numba kernel, distance field), then the variants
    alternate ``repeats`` times; medians. ``ratio_<figure>_<variant>`` is the variant's
    figure over the default's.
    """
    for extra in VARIANTS.values():
        one_trial(["task.duration=1.0"] + extra, log=False)
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in VARIANTS}
    for _ in range(repeats):
        for name, extra in VARIANTS.items():
            runs[name].append(one_trial(base + extra))
    out: dict[str, Any] = {name: _median(got) for name, got in runs.items()}
    for name in VARIANTS:
        if name == "default":
            continue
        for figure in ("wall_s", "physics_s", "filter_s", "main_thread_cpu_s", "filter_cpu_s"):
            out[f"ratio_{figure[:-2]}_{name}"] = round(
                out[name][figure] / max(out["default"][figure], 1e-9), 3)
    return out


def run(quick: bool = False) -> dict:
    """The ``trial`` benchmark of ``emds-lab-bench`` (JSON figures).

    ``default``: the shipped config (300 Hz physics, logging on); ``no_log``: logging off;
    the two alternate ``repeats`` times (medians). ``filter_and_physics``: the shipped
    filter and physics rate against live clone queries and 400 Hz physics
    (:func:`filter_and_physics`). ``dt_1ms``: 1 kHz physics, once. ``quick``: 5-s trials,
    one repeat, no ``dt_1ms``.
    """
    duration, repeats = (5.0, 1) if quick else (30.0, 5)
    base = [f"task.duration={duration}"]
    modes = {"default": True, "no_log": False}
    trials: dict[str, list[dict[str, float]]] = {m: [] for m in modes}
    one_trial(base, log=False)  # warm-up (imports, first PyBullet world), not counted
    for _ in range(repeats):
        for mode, log in modes.items():
            trials[mode].append(one_trial(base, log=log))
    out: dict[str, Any] = {"duration_s": duration, "repeats": repeats}
    out.update({mode: _median(got) for mode, got in trials.items()})
    out["log_overhead"] = {
        f"default_{clock}": round((out["default"][f"{clock}_s"] - out["no_log"][f"{clock}_s"])
                                  / out["no_log"][f"{clock}_s"], 3) for clock in ("wall", "cpu")}
    out["filter_and_physics"] = filter_and_physics(base, 1 if quick else 2)
    if not quick:
        out["dt_1ms"] = one_trial(base + ["plant.world.dt=0.001"])
    return out
