"""What ending an Experiment-1 trial 2 s after the grasp changes in its metrics, on dev seeds.

``run()`` runs each dev trial twice (``experiment=exp1`` settings, no log, the mode
attractor): for its full 30 s (``full``, the study's setting) and ended 2 s after the grasp
first holds (``early``: ``task.stop_after_grasp=2.0``, the study's setting before). A
grasp counts as held with the grasp point within 3 cm of the object's (horizontally),
while the hand has reached only within 1.5 cm in 3-D, so an early-ended trial might end
before the hand reaches, and its "stays within to the end" is judged on a shorter end;
this measures how often either happens.

Per object and condition it reports, for both settings, the grasp count, the mean times
over the trials that got there (n) and the restricted means over all trials (30 s for a
trial that did not get there; :func:`emds_lab.experiments.statistics.restricted_mean`), the
EMDS/LMDS ratios of both, and the seeds whose time to estimate, time to reach or grasp
outcome differs between the settings. The drill runs on dev seeds ``0..drill_seeds-1``,
the cylinder and the cross on ``0..seeds-1``; each trial is deterministic.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from emds_lab.bench.trial import compose_trial
from emds_lab.experiments.statistics import capped

SETTINGS = {"full": (), "early": ("task.stop_after_grasp=2.0",)}
METRICS = ("time_to_estimate", "time_to_reach")
CONDITIONS = ("emds", "lmds")


def _trial(job: tuple) -> dict[str, Any]:
    from emds_lab.tasks.runner import run_task

    label, obj, condition, seed = job
    cfg = compose_trial([f"object={obj}", f"seed={seed}", f"condition={condition}",
                         *SETTINGS[label]], log=False)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        metrics = run_task(cfg, Path(tmp)).metrics
    return {"setting": label, "object": obj, "condition": condition, "seed": seed,
            "wall_s": time.perf_counter() - start} | {
        k: metrics.get(k) for k in (*METRICS, "estimated_at_start", "grasped", "failure",
                                    "duration")}


def _r(x: float | None) -> float | None:
    return None if x is None else round(float(x), 3)


def _cell(trials: list[dict]) -> dict[str, Any]:
    kept = [t for t in trials if not t["estimated_at_start"]]
    out: dict[str, Any] = {"n": len(trials), "flagged": len(trials) - len(kept),
                           "grasped": sum(bool(t["grasped"]) for t in trials),
                           "wall_s_mean": _r(np.mean([t["wall_s"] for t in trials]))}
    for metric in METRICS:
        got = [t[metric] for t in kept if t[metric] is not None]
        out[f"{metric}_mean"] = _r(np.mean(got)) if got else None
        out[f"{metric}_n"] = len(got)
        out[f"{metric}_restricted_mean"] = _r(capped([t[metric] for t in kept]).mean()) \
            if kept else None
    return out


def _ratio(a: float | None, b: float | None) -> float | None:
    return round(a / b, 3) if a and b else None


def summarise(rows: list[dict]) -> dict[str, Any]:
    """The report from the trials' rows (see the module docstring)."""
    out: dict[str, Any] = {}
    for obj in sorted({r["object"] for r in rows}):
        entry: dict[str, Any] = {}
        for label in SETTINGS:
            cells: dict[str, Any] = {c: _cell([r for r in rows if r["object"] == obj
                                               and r["setting"] == label and r["condition"] == c])
                                     for c in CONDITIONS}
            for metric in METRICS:
                for kind in ("mean", "restricted_mean"):
                    cells[f"{metric}_{kind}_ratio"] = _ratio(
                        cells["emds"][f"{metric}_{kind}"], cells["lmds"][f"{metric}_{kind}"])
            entry[label] = cells
        changed: dict[str, Any] = {}
        for c in CONDITIONS:
            pairs: dict[int, dict[str, dict]] = {}
            for r in rows:
                if r["object"] == obj and r["condition"] == c:
                    pairs.setdefault(r["seed"], {})[r["setting"]] = r
            pairs = {s: p for s, p in pairs.items() if len(p) == 2}

            def differs(key: str, tol: float = 1e-6) -> list[int]:
                seeds = []
                for s, p in sorted(pairs.items()):
                    a, b = p["full"][key], p["early"][key]
                    same = (a is None and b is None) or (
                        a is not None and b is not None
                        and (abs(a - b) <= tol if isinstance(a, float) else a == b))
                    if not same:
                        seeds.append(s)
                return seeds

            changed[c] = {"n_pairs": len(pairs),
                          "time_to_estimate_differs": differs("time_to_estimate"),
                          "time_to_reach_differs": differs("time_to_reach"),
                          "reached_only_when_full": [
                              s for s, p in sorted(pairs.items())
                              if p["full"]["time_to_reach"] is not None
                              and p["early"]["time_to_reach"] is None],
                          "grasped_differs": differs("grasped")}
        entry["changes"] = changed
        out[obj] = entry
    return out


def run(quick: bool = False, drill_seeds: int = 60, seeds: int = 30,
        jobs: int = 2) -> dict[str, Any]:
    """Both settings on the dev seeds; ``quick``: one cylinder seed, both conditions."""
    from joblib import Parallel, delayed

    if quick:
        plan = [("cylinder", c, 0) for c in CONDITIONS]
    else:
        plan = [(obj, c, s) for obj, n in (("drill", drill_seeds), ("cylinder", seeds),
                                           ("cross", seeds))
                for c in CONDITIONS for s in range(int(n))]
    work = [(label, obj, c, s) for obj, c, s in plan for label in SETTINGS]
    start = time.perf_counter()
    rows = Parallel(n_jobs=jobs, backend="loky")(delayed(_trial)(job) for job in work)
    return {"seeds": {"drill": [0, int(drill_seeds) - 1],
                      "cylinder_cross": [0, int(seeds) - 1]} if not quick else {"cylinder": [0, 0]},
            "settings": {k: list(v) for k, v in SETTINGS.items()},
            "wall_s": round(time.perf_counter() - start, 1),
            "results": summarise(rows)}
