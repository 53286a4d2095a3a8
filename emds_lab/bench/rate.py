"""Which physics rate and control period keep Experiment 1's results: agreement with 1 kHz.

``run()`` runs Experiment-1 EMDS trials (``experiment=exp1`` settings: trials end 2 s after
the grasp, no plots, no log) for each object and seed under several (physics step
``plant.world.dt``, control period ``plant.plant.control_period``, measurement model) settings,
one process, one trial at a time, and reports per setting the per-seed differences of
``time_to_estimate`` and ``time_to_reach`` from the 1-kHz / 100-Hz / live-clone reference,
the success rates, and the wall time per trial (so the speed and the agreement of a setting
are read side by side). ``jsonl``: also append one line per trial to that file.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from emds_lab.bench.trial import compose_trial

#: (label, physics step s, control period s, measurement)
SETTINGS = (
    ("dt1ms_cp10ms_live", 0.001, 0.01, "live"),
    ("dt2ms_cp10ms_live", 0.002, 0.01, "live"),
    ("dt2ms_cp10ms_field", 0.002, 0.01, "field"),
    ("dt2.5ms_cp10ms_field", 0.0025, 0.01, "field"),
    ("dt3.3ms_cp10ms_field", 0.01 / 3, 0.01, "field"),
)
METRICS = ("time_to_estimate", "time_to_reach")


def _trial(obj: str, seed: int, dt: float, period: float, measurement: str) -> dict[str, Any]:
    from emds_lab.tasks.runner import run_task

    cfg = compose_trial([f"object={obj}", f"seed={seed}", "task.stop_after_grasp=2.0",
                         f"plant.world.dt={dt}", f"plant.plant.control_period={period}",
                         f"estimator.measurement={measurement}"], log=False)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        result = run_task(cfg, Path(tmp))
        wall = time.perf_counter() - start
    return {k: result.metrics.get(k) for k in (*METRICS, "grasped")} | {"wall_s": wall}


def _summary(rows: dict, reference: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for label, trials in rows.items():
        entry: dict[str, Any] = {"n": len(trials),
                                 "wall_s_mean": round(float(np.mean([t["wall_s"] for t in
                                                                    trials.values()])), 3)}
        for metric in METRICS:
            values = [t[metric] for t in trials.values() if t[metric] is not None]
            entry[f"{metric}_mean"] = round(float(np.mean(values)), 3) if values else None
            entry[f"{metric}_success"] = round(len(values) / len(trials), 3)
            diffs = [t[metric] - rows[reference][key][metric] for key, t in trials.items()
                     if t[metric] is not None and rows[reference][key][metric] is not None]
            if diffs and label != reference:
                entry[f"{metric}_diff_median"] = round(float(np.median(diffs)), 3)
                entry[f"{metric}_abs_diff_median"] = round(float(np.median(np.abs(diffs))), 3)
                entry[f"{metric}_same_within_0.1s"] = round(
                    float(np.mean(np.abs(diffs) <= 0.1)), 3)
        entry["grasped"] = round(float(np.mean([bool(t["grasped"]) for t in trials.values()])), 3)
        out[label] = entry
    return out


def run(quick: bool = False, seeds: int = 10, jsonl: str | None = None,
        objects: tuple[str, ...] = ("cylinder", "cross", "drill"),
        settings: tuple[str, ...] | None = None) -> dict[str, Any]:
    """Agreement of each setting with the first (1 kHz physics, live clone), per metric."""
    objects = ("cylinder",) if quick else tuple(objects)
    seeds = 2 if quick else seeds
    rows: dict[str, dict] = {label: {} for label, *_ in SETTINGS}
    for obj in objects:
        for seed in range(seeds):
            for label, dt, period, measurement in SETTINGS:
                if settings is not None and label not in settings:
                    continue
                trial = _trial(obj, seed, dt, period, measurement)
                rows[label][(obj, seed)] = trial
                if jsonl:
                    with open(jsonl, "a") as fh:
                        fh.write(json.dumps({"setting": label, "object": obj, "seed": seed}
                                            | trial) + "\n")
    return summarise(rows, objects, seeds)


def summarise(rows: dict, objects, seeds: int, reference: str = SETTINGS[0][0]) -> dict[str, Any]:
    """The JSON report of :func:`run` from rows ``{setting: {(object, seed): trial}}``."""
    return {"objects": list(objects), "seeds": seeds,
            "settings": {label: {"dt": dt, "control_period": cp, "measurement": m}
                         for label, dt, cp, m in SETTINGS},
            "results": _summary(rows, reference)}
