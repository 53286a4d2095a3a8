"""``field`` against ``live`` in closed-loop Experiment-1 trials: likelihoods and outcomes.

``run()`` runs Experiment-1 EMDS trials (trials end 2 s after the grasp, no log, no plot) per
object and dev seed twice in this process, once with each measurement model driving the
filter (``estimator.measurement=live`` / ``field``). In every trial, each time the filter
scores particles while a link senses contact, the *other* model is asked too, on the same
particles with the same reach and saturation, and the two per-particle log-likelihoods are
compared: their correlation, the share of (particle, link) contact verdicts
(``distance < contact_margin``) that agree, the median |distance difference| where both
found the object, and whether both rank the same particle first. Per object the report
gives, for each model, how many trials localised the object (``time_to_estimate``),
reached it (``time_to_reach``) and grasped it, the per-seed differences of those times
where both succeeded, and the seeds whose outcome differs. ``trials`` lists every trial.
Nothing is printed.
"""

from __future__ import annotations

import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from emds_lab.bench.trial import compose_trial

OBJECTS = ("cylinder", "cross", "drill")
MODELS = ("live", "field")
TIMES = ("time_to_estimate", "time_to_reach")


@contextmanager
def _shadowed(records: list[dict], models: dict):
    """While inside, every particle scoring with a contact also asks the other model."""
    from emds_lab.estimation.likelihood import log_likelihood, needed_range
    from emds_lab.estimation.particle_filter import ParticleFilter

    score = ParticleFilter._score

    def shadow_score(self, particles, observed):  # ParticleFilter._score, plus the shadow
        params, query = self.config.likelihood, self.model.query_distance
        saturate, reach = needed_range(observed, params, query)
        mine = self.model.measure(particles, reach, saturate)
        self.n_evaluated_ += mine.n_evaluated
        log_l = log_likelihood(mine, observed, params, query)
        if not observed.in_contact.any():
            return log_l
        other = models["field"] if self.model is models["live"] else models["live"]
        if other is models["field"]:
            other._sync_samples()  # the live model's sync moved the clone's hand
        theirs = other.measure(particles, reach, saturate)
        log_other = log_likelihood(theirs, observed, params, query)
        both = np.isfinite(mine.distance) & np.isfinite(theirs.distance)
        margin = params.contact_margin
        records.append({
            "corr": (float(np.corrcoef(log_l, log_other)[0, 1])
                     if log_l.std() > 0 and log_other.std() > 0 else None),
            "verdicts": float(np.mean((mine.distance < margin) == (theirs.distance < margin))),
            "distance_diff": (float(np.median(np.abs(mine.distance[both]
                                                     - theirs.distance[both])))
                              if both.any() else None),
            "same_best": bool(np.argmax(log_l) == np.argmax(log_other)),
        })
        return log_l

    ParticleFilter._score = shadow_score
    try:
        yield
    finally:
        ParticleFilter._score = score


def _trial(obj: str, seed: int, drive: str) -> dict[str, Any]:
    import emds_lab.experiments.exp1.search_grasp as search_grasp
    from emds_lab.sim.clone_field import FieldMeasurement
    from emds_lab.tasks.runner import run_task

    cfg = compose_trial([f"object={obj}", f"seed={seed}", "task.stop_after_grasp=2.0",
                         f"estimator.measurement={drive}"], log=False)
    models: dict = {}
    records: list[dict] = []
    build = search_grasp.measurement_model

    def both_models(clone, kind):
        models["live"], models["field"] = clone, FieldMeasurement(clone)
        return models[kind]

    search_grasp.measurement_model = both_models
    try:
        with tempfile.TemporaryDirectory() as tmp, _shadowed(records, models):
            start = time.perf_counter()
            metrics = run_task(cfg, Path(tmp)).metrics
            wall = time.perf_counter() - start
    finally:
        search_grasp.measurement_model = build
    corr = [r["corr"] for r in records if r["corr"] is not None]
    diffs = [r["distance_diff"] for r in records if r["distance_diff"] is not None]
    return {"object": obj, "seed": seed, "measurement": drive,
            **{k: metrics.get(k) for k in (*TIMES, "grasped", "failure")},
            "wall_s": round(wall, 2), "n_compared": len(records),
            "corr_median": round(float(np.median(corr)), 4) if corr else None,
            "corr_p10": round(float(np.percentile(corr, 10)), 4) if corr else None,
            "verdicts_agree": (round(float(np.mean([r["verdicts"] for r in records])), 4)
                               if records else None),
            "distance_diff_median_m": round(float(np.median(diffs)), 5) if diffs else None,
            "same_best": (round(float(np.mean([r["same_best"] for r in records])), 3)
                          if records else None)}


def summarise(trials: list[dict[str, Any]]) -> dict[str, Any]:
    """Per object: successes per model, time differences, differing seeds, agreement."""
    out: dict[str, Any] = {}
    for obj in dict.fromkeys(t["object"] for t in trials):
        rows = {(t["measurement"], t["seed"]): t for t in trials if t["object"] == obj}
        seeds = sorted({s for _, s in rows})
        entry: dict[str, Any] = {"seeds": [seeds[0], seeds[-1]], "n": len(seeds)}
        for model in MODELS:
            got = [rows[(model, s)] for s in seeds if (model, s) in rows]
            for metric in TIMES:
                entry[f"{model}_{metric}_success"] = sum(t[metric] is not None for t in got)
            entry[f"{model}_grasped"] = sum(bool(t["grasped"]) for t in got)
        paired = [(rows[("live", s)], rows[("field", s)]) for s in seeds
                  if ("live", s) in rows and ("field", s) in rows]
        for metric in TIMES:
            d = [f[metric] - lv[metric] for lv, f in paired
                 if lv[metric] is not None and f[metric] is not None]
            entry[f"{metric}_diff_median"] = round(float(np.median(d)), 3) if d else None
            entry[f"{metric}_abs_diff_median"] = (round(float(np.median(np.abs(d))), 3)
                                                  if d else None)
            entry[f"{metric}_abs_diff_max"] = round(float(np.max(np.abs(d))), 3) if d else None
        entry["seeds_with_different_outcome"] = [
            lv["seed"] for lv, f in paired
            if any((lv[m] is None) != (f[m] is None) for m in TIMES)
            or bool(lv["grasped"]) != bool(f["grasped"])]
        corr = [t["corr_median"] for t in rows.values() if t["corr_median"] is not None]
        entry["likelihood_corr_median"] = round(float(np.median(corr)), 4) if corr else None
        verdicts = [t["verdicts_agree"] for t in rows.values() if t["verdicts_agree"] is not None]
        entry["verdicts_agree_mean"] = round(float(np.mean(verdicts)), 4) if verdicts else None
        diffs = [t["distance_diff_median_m"] for t in rows.values()
                 if t["distance_diff_median_m"] is not None]
        entry["distance_diff_median_m"] = round(float(np.median(diffs)), 5) if diffs else None
        same = [t["same_best"] for t in rows.values() if t["same_best"] is not None]
        entry["same_best_particle"] = round(float(np.mean(same)), 3) if same else None
        for model in MODELS:
            walls = [t["wall_s"] for (m, _), t in rows.items() if m == model]
            entry[f"{model}_wall_s_mean"] = round(float(np.mean(walls)), 2) if walls else None
        out[obj] = entry
    return out


def run(quick: bool = False, seeds: int = 20, objects: tuple[str, ...] = OBJECTS,
        first_seed: int = 0) -> dict[str, Any]:
    """The ``field`` benchmark of ``emds-lab-bench``: dev seeds ``first_seed`` onwards."""
    objects, seeds = (("cylinder",), 2) if quick else (tuple(objects), seeds)
    seed_range = range(first_seed, first_seed + seeds)
    if seed_range.stop > 1000:
        raise ValueError("the field benchmark runs dev seeds only (< 1000)")
    trials = [_trial(obj, seed, drive) for obj in objects for seed in seed_range
              for drive in MODELS]
    return {"objects": list(objects), "seeds": [seed_range.start, seed_range.stop - 1],
            "per_object": summarise(trials), "trials": trials}
