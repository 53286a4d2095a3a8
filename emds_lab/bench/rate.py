"""Which physics rate keeps Experiment 1's results: agreement with 1 kHz, per seed.

``run()`` runs Experiment-1 trials (``experiment=exp1`` settings: trials end 2 s after the
grasp, no plots, no log) under several physics steps ``plant.world.dt`` (control period
10 ms, the filter's ``field`` measurements) for each object: EMDS on dev seeds
``0..seeds-1`` and LMDS on ``0..lmds_seeds-1``. It reports per setting and object the
per-seed differences of ``time_to_estimate`` and ``time_to_reach`` from the 1-kHz reference
(median |difference|, share within 0.1 s), the means, the success rates and the wall time
per trial, so the agreement and the speed of a setting are read side by side. Trials run in
``jobs`` processes (each trial is deterministic: the figures do not depend on it).
``jsonl``: also append one line per trial to that file. ``summarise_jsonl`` rebuilds the
report from such a file.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from emds_lab.bench.trial import compose_trial

#: (label, physics step s, control period s, measurement); the first is the reference.
SETTINGS = (
    ("dt1ms_field", 0.001, 0.01, "field"),
    ("dt2.5ms_field", 0.0025, 0.01, "field"),
    ("dt3.3ms_field", 0.01 / 3, 0.01, "field"),
)
METRICS = ("time_to_estimate", "time_to_reach")
OBJECTS = ("cylinder", "cross", "drill")


def _trial(obj: str, seed: int, dt: float, period: float, measurement: str,
           condition: str = "emds") -> dict[str, Any]:
    from emds_lab.tasks.runner import run_task

    cfg = compose_trial([f"object={obj}", f"seed={seed}", "task.stop_after_grasp=2.0",
                         f"condition={condition}", f"plant.world.dt={dt}",
                         f"plant.plant.control_period={period}",
                         f"estimator.measurement={measurement}"], log=False)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        result = run_task(cfg, Path(tmp))
        wall = time.perf_counter() - start
    return {k: result.metrics.get(k) for k in (*METRICS, "grasped", "failure")} | {
        "wall_s": wall}


def _row(job: tuple) -> dict[str, Any]:
    label, dt, period, measurement, obj, seed, condition = job
    return {"setting": label, "object": obj, "seed": seed, "condition": condition} | _trial(
        obj, seed, dt, period, measurement, condition)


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


def summarise(rows: dict, objects, seeds: int, reference: str = SETTINGS[0][0]) -> dict[str, Any]:
    """The JSON report from rows ``{setting: {key: trial}}`` (key: ``(object, seed)`` or
    ``(condition, object, seed)``): all trials, then per object."""
    out = {"objects": list(objects), "seeds": seeds,
           "settings": {label: {"dt": dt, "control_period": cp, "measurement": m}
                        for label, dt, cp, m in SETTINGS if label in rows},
           "results": _summary(rows, reference)}
    per_object = {}
    for obj in objects:
        sub = {label: {k: t for k, t in trials.items() if obj in k} for label, trials in
               rows.items()}
        if all(sub.values()):
            per_object[obj] = _summary(sub, reference)
    if len(per_object) > 1:
        out["per_object"] = per_object
    return out


def summarise_jsonl(lines: Iterable[str], seeds: int | None = None) -> dict[str, Any]:
    """:func:`summarise` of the trials in JSON lines written by :func:`run` (``jsonl``),
    keeping the keys that every setting ran."""
    rows: dict[str, dict] = {}
    for line in lines:
        trial = json.loads(line)
        key = (trial.get("condition", "emds"), trial["object"], trial["seed"])
        rows.setdefault(trial["setting"], {})[key] = trial
    if not rows:
        raise ValueError("no trials to summarise: the JSON lines hold none")
    common = set.intersection(*(set(trials) for trials in rows.values()))
    rows = {label: {k: t for k, t in trials.items() if k in common}
            for label, trials in rows.items()}
    objects = [o for o in OBJECTS if any(k[1] == o for k in common)]
    return summarise(rows, objects, seeds if seeds is not None else
                     len({k[2] for k in common}))


def run(quick: bool = False, seeds: int = 50, lmds_seeds: int = 20, jsonl: str | None = None,
        objects: tuple[str, ...] = OBJECTS, jobs: int = 2) -> dict[str, Any]:
    """Agreement of each setting with the first (1 kHz physics), per metric and object."""
    from joblib import Parallel, delayed

    objects = ("cylinder",) if quick else tuple(objects)
    seeds, lmds_seeds = (2, 0) if quick else (int(seeds), int(lmds_seeds))
    work = [(label, dt, period, measurement, obj, seed, condition)
            for condition, n in (("emds", seeds), ("lmds", lmds_seeds))
            for obj in objects for seed in range(n)
            for label, dt, period, measurement in SETTINGS]
    done = Parallel(n_jobs=jobs, backend="loky")(delayed(_row)(job) for job in work)
    lines = [json.dumps(row) for row in done]
    if jsonl:
        with open(jsonl, "a") as fh:
            fh.write("".join(line + "\n" for line in lines))
    out = summarise_jsonl(lines, seeds)
    out["lmds_seeds"] = lmds_seeds
    return out
