"""What re-seeding the particle filter at a bottleneck changes in Experiment 1, on dev seeds.

``run()`` runs Experiment-1 trials (``experiment=exp1`` settings: trials end 2 s after the
grasp, no plots, no log, the mode attractor unless ``estimate`` says otherwise) twice per
seed: with the filter as the task configures it (``now``: ``estimator.reseed_ess`` 0.1,
10,000 candidates) and with the filter before bottleneck re-seeding (``previous``:
``reseed_ess`` 0, 3,000 candidates, as in the shipped teacher samples). The drill runs on dev
seeds ``0..drill_seeds-1``, the cylinder and the cross on ``0..seeds-1``, both conditions.

Per setting, object and condition it reports the grasp count and the failures, the mean
times and the EMDS/LMDS ratios of the mean times (reached trials only, as on the results
page), and the filter's time per trial; per object the seeds whose grasp outcome differs
between the settings. Trials run in ``jobs`` processes; each is deterministic.
"""

from __future__ import annotations

import tempfile
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from emds_lab.bench.trial import compose_trial

#: label -> overrides of the estimator
SETTINGS = {
    "now": (),
    "previous": ("estimator.reseed_ess=0.0", "estimator.recovery_candidates=3000"),
}
METRICS = ("time_to_estimate", "time_to_reach")
CONDITIONS = ("emds", "lmds")


def _trial(job: tuple) -> dict[str, Any]:
    from emds_lab.tasks.runner import run_task

    label, obj, condition, seed, estimate = job
    cfg = compose_trial([f"object={obj}", f"seed={seed}", f"condition={condition}",
                         "task.stop_after_grasp=2.0", f"task.estimate={estimate}",
                         *SETTINGS[label]], log=False)
    with tempfile.TemporaryDirectory() as tmp:
        metrics = run_task(cfg, Path(tmp)).metrics
    return {"setting": label, "object": obj, "condition": condition, "seed": seed} | {
        k: metrics.get(k) for k in (*METRICS, "estimated_at_start", "grasped", "failure",
                                    "filter_time_s")}


def _mean(values: list[float]) -> float | None:
    return round(float(np.mean(values)), 3) if values else None


def _cell(trials: list[dict]) -> dict[str, Any]:
    usable = [t for t in trials if not t["estimated_at_start"]]
    out: dict[str, Any] = {"n": len(trials),
                           "grasped": sum(bool(t["grasped"]) for t in trials),
                           "failures": dict(Counter(t["failure"] for t in trials
                                                    if t["failure"]))}
    for metric in METRICS:
        values = [t[metric] for t in usable if t[metric] is not None]
        out[f"{metric}_mean"], out[f"{metric}_n"] = _mean(values), len(values)
    out["filter_time_s_mean"] = _mean([t["filter_time_s"] for t in trials])
    return out


def summarise(rows: list[dict]) -> dict[str, Any]:
    """The report from the trials' rows (see the module docstring)."""
    out: dict[str, Any] = {}
    objects = sorted({r["object"] for r in rows})
    for obj in objects:
        entry: dict[str, Any] = {}
        for label in SETTINGS:
            cells = {c: _cell([r for r in rows if r["object"] == obj and r["setting"] == label
                               and r["condition"] == c]) for c in CONDITIONS}
            cells = {c: cell for c, cell in cells.items() if cell["n"]}
            if {"emds", "lmds"} <= set(cells):
                for metric in METRICS:
                    e, lm = cells["emds"][f"{metric}_mean"], cells["lmds"][f"{metric}_mean"]
                    cells[f"{metric}_ratio"] = round(e / lm, 3) if e and lm else None
            entry[label] = cells
        changed = {}
        for c in CONDITIONS:
            by_seed = {}
            for r in rows:
                if r["object"] == obj and r["condition"] == c:
                    by_seed.setdefault(r["seed"], {})[r["setting"]] = bool(r["grasped"])
            changed[c] = {
                "grasped_now_only": sorted(s for s, g in by_seed.items()
                                           if g.get("now") and g.get("previous") is False),
                "grasped_previous_only": sorted(s for s, g in by_seed.items()
                                                if g.get("previous") and g.get("now") is False)}
        entry["outcome_changes"] = changed
        out[obj] = entry
    return out


def run(quick: bool = False, drill_seeds: int = 60, seeds: int = 30, estimate: str = "mode",
        jobs: int = 2) -> dict[str, Any]:
    """Both settings on the dev seeds; ``quick``: one cylinder seed, EMDS only."""
    from joblib import Parallel, delayed

    if quick:
        plan = [("cylinder", "emds", 0)]
    else:
        plan = [(obj, c, s) for obj, n in (("drill", drill_seeds), ("cylinder", seeds),
                                           ("cross", seeds))
                for c in CONDITIONS for s in range(int(n))]
    work = [(label, obj, c, s, estimate) for obj, c, s in plan for label in SETTINGS]
    rows = Parallel(n_jobs=jobs, backend="loky")(delayed(_trial)(job) for job in work)
    return {"estimate": estimate, "seeds": {"drill": [0, int(drill_seeds) - 1],
                                             "cylinder_cross": [0, int(seeds) - 1]}
            if not quick else {"cylinder": [0, 0]},
            "settings": {k: list(v) for k, v in SETTINGS.items()},
            "results": summarise(rows)}
