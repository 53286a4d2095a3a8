"""Speed of one Experiment 1 trial: the whole closed loop with MCAP logging on.

Runs ``task=search_grasp`` (EMDS, cylinder, seed 0; 30 s of plant time, quick: 10 s) through
:func:`emds_lab.tasks.runner.run_task` into a temporary directory and reports the wall time,
the real-time factor (plant seconds per wall second) and the split: physics (the plant's
``step``), filter (the estimator's ``update``), logging (``RunLogger.write`` and the task's
scene), and the rest (observe, DS, signal, metrics). Fig. 7 is not drawn (``task.plot=false``):
plotting is not part of the loop. The shipped config is compared, in the same process, with the
previous implementation (live clone queries, 2-ms physics), with 1-ms physics, and with
logging off.
"""

from __future__ import annotations

import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable

import emds_lab.experiments  # noqa: F401  (registers the experiments' config schemas)
from emds_lab.paths import CONF_DIR


class _Timer:
    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    def wrap(self, label: str, fn: Callable) -> Callable:
        def timed(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[label] = self.seconds.get(label, 0.0) + time.perf_counter() - start
        return timed


@contextmanager
def _instrumented(timer: _Timer):
    """Time plant.step, estimator.update and the log writes of every trial built inside."""
    from emds_lab.experiments.exp1.search_grasp import SearchGraspTask
    from emds_lab.log.writer import RunLogger

    build, write, scene = SearchGraspTask.build, RunLogger.write, SearchGraspTask.log_scene

    def timed_build(self, cfg, rng):
        parts = build(self, cfg, rng)
        parts.plant.step = timer.wrap("physics", parts.plant.step)
        parts.estimator.update = timer.wrap("filter", parts.estimator.update)
        return parts

    in_scene = [False]
    timed_write = timer.wrap("log_state", write)

    def state_write(self, *args, **kwargs):  # writes outside log_scene: the loop state
        return write(self, *args, **kwargs) if in_scene[0] else timed_write(self, *args, **kwargs)

    timed_scene = timer.wrap("log_scene", scene)

    def scene_with_writes(self, *args, **kwargs):
        in_scene[0] = True
        try:
            return timed_scene(self, *args, **kwargs)
        finally:
            in_scene[0] = False

    SearchGraspTask.build = timed_build
    RunLogger.write = state_write
    SearchGraspTask.log_scene = scene_with_writes
    try:
        yield
    finally:
        SearchGraspTask.build, RunLogger.write, SearchGraspTask.log_scene = build, write, scene


def compose_trial(overrides: list[str], log: bool = True):
    """The config of one ``task=search_grasp`` trial (no plot) with ``overrides``."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=["task=search_grasp", "task.plot=false",
                                            f"log.enabled={str(log).lower()}"] + overrides)


def one_trial(overrides: list[str], log: bool = True) -> dict[str, float]:
    """Wall time and split of one trial composed with ``overrides``."""
    from emds_lab.tasks.runner import run_task

    cfg = compose_trial(overrides, log)
    timer = _Timer()
    with tempfile.TemporaryDirectory() as tmp, _instrumented(timer):
        start = time.perf_counter()
        result = run_task(cfg, Path(tmp))
        wall = time.perf_counter() - start
        mcap_bytes = (Path(tmp) / "run.mcap").stat().st_size if log else 0
    plant_s = float(result.trajectory.t[-1])
    split = {k: round(v, 3) for k, v in timer.seconds.items()}
    logging_s = split.get("log_state", 0.0) + split.get("log_scene", 0.0)
    return {"wall_s": round(wall, 3), "plant_s": round(plant_s, 2),
            "real_time_factor": round(plant_s / wall, 2),
            "physics_s": split.get("physics", 0.0), "filter_s": split.get("filter", 0.0),
            "logging_s": round(logging_s, 3), "log_state_s": split.get("log_state", 0.0),
            "log_scene_s": split.get("log_scene", 0.0),
            "other_s": round(wall - split.get("physics", 0.0) - split.get("filter", 0.0)
                             - logging_s, 3),
            "mcap_kb": round(mcap_bytes / 1024), "time_to_reach": result.metrics["time_to_reach"]}


#: The previous implementation, still selectable by config: live clone queries, 500 Hz physics.
OLD = ["estimator.measurement=live", "plant.world.dt=0.002"]
#: The distance-field measurement model.
FIELD = ["estimator.measurement=field"]


def run(quick: bool = False) -> dict:
    """The ``trial`` benchmark of ``emds-lab-bench`` (JSON figures).

    ``default``: the shipped config (live clone queries, 400 Hz physics, logging on);
    ``field``: the same with ``estimator.measurement=field``; ``old``: the previous
    implementation (``plant.world.dt=0.002``, live) in the same process; ``dt_1ms``: 1 kHz
    physics; ``no_log``: logging off. A 1-s trial of each
    path runs first, untimed, so one-time costs (imports, the numba kernel, the object's
    distance field when not cached) are not charged to either; then ``default``, ``field``
    and ``old`` run twice, interleaved, and the faster run of each is reported (the load of a
    shared machine drifts). ``quick`` runs each once, for 10 s, and skips the rest.
    """
    duration = 10.0 if quick else 30.0
    base = [f"task.duration={duration}"]
    variants = {"default": base, "field": base + FIELD, "old": base + OLD}
    for warm in variants.values():
        one_trial(warm[1:] + ["task.duration=1.0"])  # warm[0] is the duration
    # interleaved repeats, the fastest of each kept: the machine's load drifts
    runs: dict[str, list[dict]] = {name: [] for name in variants}
    for _ in range(1 if quick else 2):
        for name, overrides in variants.items():
            runs[name].append(one_trial(overrides))
    out: dict[str, Any] = {"duration_s": duration}
    for name, trials in runs.items():
        out[name] = min(trials, key=lambda r: r["wall_s"])
        out[name]["wall_s_all"] = [r["wall_s"] for r in trials]
    for new in ("default", "field"):
        out[f"speedup_wall_{new}"] = round(out["old"]["wall_s"] / out[new]["wall_s"], 2)
        out[f"speedup_filter_{new}"] = round(
            out["old"]["filter_s"] / max(out[new]["filter_s"], 1e-9), 2)
        out[f"speedup_physics_{new}"] = round(
            out["old"]["physics_s"] / max(out[new]["physics_s"], 1e-9), 2)
    if not quick:
        out["dt_1ms"] = one_trial(base + ["plant.world.dt=0.001"])
        out["no_log"] = one_trial(base, log=False)
    return out
