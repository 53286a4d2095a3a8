"""Why drill trials fail: where the particles end along the body, and whether the touches
ruled the true pose out.

``run()`` runs Experiment-1 drill trials (``experiment=exp1`` settings: trials end 2 s after
the grasp, no plots, no log, mode attractor) on dev seeds ``0..seeds-1`` in both conditions,
with the filter as configured (``now``) and before bottleneck re-seeding (``previous``, see
:mod:`emds_lab.bench.reseed`). In every trial the true pose is scored on each fused
observation beside the particles (the diagnosis only reads the filter; the trial is the
same bit for bit). Per trial it reports:

* ``along_error``, ``across_error``: the particles' weighted mean minus the true position,
  along the body's axis (object x) and across it, at the end (m), and ``along_std`` the
  particles' weighted std along the axis;
* ``along_span``: the particles' extent along the axis at the end (m), and
  ``truth_in_span``: whether the true place lies within it;
* ``truth_deficit``: the sum over updates of min(0, log l(truth) - max log l(particles)),
  how far the touches put the true pose behind the best particle.

Per setting and condition it summarises the failures (the trials not grasped).
"""

from __future__ import annotations

import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any
from unittest.mock import patch

import numpy as np

from emds_lab.bench.reseed import CONDITIONS, SETTINGS
from emds_lab.bench.trial import compose_trial


@contextmanager
def _scored_truth(record: dict[str, Any]):
    """Score the true pose on every fused observation of the trials built inside."""
    from emds_lab.estimation.measurement import aggregate_contacts
    from emds_lab.estimation.particle_filter import ParticleFilter
    from emds_lab.experiments.exp1.search_grasp import SearchGraspTask

    build, update = SearchGraspTask.build, ParticleFilter.update

    def built(self, cfg, rng):
        parts = build(self, cfg, rng)
        record["plant"] = parts.plant
        return parts

    def scored(self, observation):
        belief = update(self, observation)
        if belief.updated:
            truth = np.asarray(record["plant"].world.object_poses(), dtype=float)[0, :3]
            cfg = self.config
            observed = aggregate_contacts(observation.contacts, self.model.link_names,
                                          cfg.min_force, cfg.ignore_contacts_below_z)
            pose = cfg.pose_vector(tuple(truth), 0.0)[None, :]
            n_evaluated = self.n_evaluated_  # the diagnosis is not the filter's work
            log_truth = float(self._score(pose, observed)[0])
            log_best = float(self._score(self.particles_, observed).max())
            self.n_evaluated_ = n_evaluated
            record["deficit"] += min(0.0, log_truth - log_best)
            record["truth"], record["belief"] = truth, belief
        return belief

    with patch.object(SearchGraspTask, "build", built), \
            patch.object(ParticleFilter, "update", scored):
        yield


def _trial(job: tuple) -> dict[str, Any]:
    from emds_lab.tasks.runner import run_task

    label, condition, seed = job
    cfg = compose_trial(["object=drill", f"seed={seed}", f"condition={condition}",
                         "task.stop_after_grasp=2.0", *SETTINGS[label]], log=False)
    record: dict[str, Any] = {"deficit": 0.0, "truth": None, "belief": None}
    with tempfile.TemporaryDirectory() as tmp, _scored_truth(record):
        metrics = run_task(cfg, Path(tmp)).metrics
    out = {"setting": label, "condition": condition, "seed": seed,
           "grasped": bool(metrics["grasped"]), "failure": metrics["failure"],
           "truth_deficit": round(record["deficit"], 3)}
    belief, truth = record["belief"], record["truth"]
    if belief is not None:
        axis = np.array([np.cos(truth[2]), np.sin(truth[2])])
        normal = np.array([-axis[1], axis[0]])
        offset = np.asarray(belief.particles)[:, :2] - truth[:2]
        w = np.asarray(belief.weights) / np.sum(belief.weights)
        along = offset @ axis
        mean = float(w @ along)
        out.update({"along_error": round(mean, 4),
                    "along_std": round(float(np.sqrt(w @ (along - mean) ** 2)), 4),
                    "across_error": round(float(w @ (offset @ normal)), 4),
                    "along_span": round(float(along.max() - along.min()), 4),
                    "truth_in_span": bool(along.min() <= 0.0 <= along.max())})
    return out


def _summary(rows: list[dict]) -> dict[str, Any]:
    failed = [r for r in rows if not r["grasped"] and "along_error" in r]
    out: dict[str, Any] = {"n": len(rows), "grasped": sum(r["grasped"] for r in rows),
                           "failed": len(failed)}
    if failed:
        along = [abs(r["along_error"]) for r in failed]
        across = [abs(r["across_error"]) for r in failed]
        deficits = [r["truth_deficit"] for r in failed]
        lost = [r for r in failed if not r["truth_in_span"]]
        out.update({
            "failed_along_error_abs_range_m": [round(min(along), 4), round(max(along), 4)],
            "failed_across_error_abs_max_m": round(max(across), 4),
            "failed_along_std_range_m": [round(min(r["along_std"] for r in failed), 4),
                                         round(max(r["along_std"] for r in failed), 4)],
            "failed_truth_outside_particles": len(lost),
            "failed_truth_outside_span_range_m": (
                [round(min(r["along_span"] for r in lost), 4),
                 round(max(r["along_span"] for r in lost), 4)] if lost else None),
            "failed_truth_deficit_median": round(float(np.median(deficits)), 3),
            "failed_truth_deficit_sorted": sorted(deficits)})
    return out


def run(quick: bool = False, seeds: int = 60, jobs: int = 2) -> dict[str, Any]:
    """Both settings on drill dev seeds; ``quick``: one seed, EMDS, the shipped filter."""
    from joblib import Parallel, delayed

    work = [("now", "emds", 0)] if quick else [
        (label, c, s) for label in SETTINGS for c in CONDITIONS for s in range(int(seeds))]
    rows = Parallel(n_jobs=jobs, backend="loky")(delayed(_trial)(job) for job in work)
    summary = {label: {c: _summary([r for r in rows if r["setting"] == label
                                    and r["condition"] == c])
                       for c in CONDITIONS if any(r["setting"] == label and
                                                  r["condition"] == c for r in rows)}
               for label in SETTINGS if any(r["setting"] == label for r in rows)}
    return {"seeds": [0, 0] if quick else [0, int(seeds) - 1],
            "settings": {k: list(v) for k, v in SETTINGS.items()},
            "summary": summary, "trials": rows}
