"""What the belief says when the hand closes: could a grasp at that moment succeed?

A grasp holds when the hand's grasp point ends within ``2 tolerance`` (3 cm) of the object's
(:func:`~emds_lab.experiments.exp1.metrics.grasp_holds`). The hand commits to a place
when it closes on the object: two fingers touching and the hand closed (closure >= 0.3),
sensed alone, as the un-blocking rule sees it. At the first such step of a trial
(``first``) and at the last (``last``: the onset of the hold the trial ends in, or of the
last hold before the hand let go) this benchmark reads the particle filter's belief and
asks it two questions:

* ``p_here``: the belief's probability that the object's position lies within 3 cm of the
  hand's grasp point (horizontally): its own forecast that the grasp it is making holds;
* ``p_best``: the most any place could get, the largest belief mass within 3 cm of one
  point (:func:`best_mass_within`): what a grasp committed at that moment could expect
  wherever it went, given what the touches had said so far.

Summed over a cell's trials, ``1 - p_best`` is the number of failures the belief itself
expects of a policy that closes when this one does; set beside the failures counted, it
says whether the failures are information the hand did not have (forecast close to the
count) or a choice it made badly (count well above the forecast). LMDS (h = 1) approaches
to grasp from the start and closes at its first touch of the object; EMDS closes when h_s
lets it, later and on more touches.

``run()`` runs Experiment-1 trials (the study's settings: 30-s trials, no log, mode
attractor) in both conditions, the drill on dev seeds ``0..drill_seeds-1`` and the cylinder
and the cross on ``0..seeds-1``, or every object on ``seeds=(first, stop)``
(``emds-lab-bench commit --seeds 6000:6050`` reads the held-out trials of the results
page; the trials are the page's bit for bit, and their outcomes are checked against its
CSV when it is given). The diagnosis only reads the belief; the trial is unchanged.
"""

from __future__ import annotations

import csv
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any
from unittest.mock import patch

import numpy as np

from emds_lab.bench.trial import compose_trial

CONDITIONS = ("emds", "lmds")
OBJECTS = ("cylinder", "cross", "drill")


def mass_within(points: np.ndarray, weights: np.ndarray, centre: np.ndarray,
                radius: float) -> float:
    """The normalised weight of the points within ``radius`` of ``centre``.

    Parameters
    ----------
    points : array, shape (n, 2)
    weights : array, shape (n,)
        Non-negative, not all zero.
    centre : array, shape (2,)
    radius : float
    """
    points, weights = np.asarray(points, dtype=float), np.asarray(weights, dtype=float)
    inside = np.sum((points - np.asarray(centre, dtype=float)) ** 2, axis=1) <= radius**2
    return float(weights[inside].sum() / weights.sum())


def best_mass_within(points: np.ndarray, weights: np.ndarray, radius: float,
                     extra: np.ndarray | None = None) -> tuple[float, np.ndarray]:
    """The largest weight within ``radius`` of one centre, over the points as centres.

    The centres tried are the points themselves (and the rows of ``extra``): a lower bound
    on the maximum over the plane, exact when the best disc is centred on a point.

    Returns
    -------
    mass : float
    centre : array, shape (2,)
    """
    points, weights = np.asarray(points, dtype=float), np.asarray(weights, dtype=float)
    centres = points if extra is None else np.vstack([points, np.atleast_2d(extra)])
    d2 = np.sum((centres[:, None, :] - points[None, :, :]) ** 2, axis=2)
    masses = (d2 <= radius**2) @ weights / weights.sum()
    best = int(np.argmax(masses))
    return float(masses[best]), centres[best].copy()


def read_belief(particles: np.ndarray, weights: np.ndarray, hand: np.ndarray,
                truth: np.ndarray, radius: float) -> dict[str, float]:
    """What one belief says of a grasp at ``hand`` (x, y): ``p_here``, ``p_best`` (see the
    module docstring), and its std in all (``std_m``) and along the object's x axis
    (``along_std_m``, the drill's body) of the particles' positions."""
    points = np.asarray(particles, dtype=float)[:, :2]
    weights = np.asarray(weights, dtype=float)
    p_best, _ = best_mass_within(points, weights, radius, extra=hand)
    w = weights / weights.sum()
    mean = w @ points
    axis = np.array([np.cos(truth[2]), np.sin(truth[2])])
    along = (points - mean) @ axis
    return {"p_here": round(mass_within(points, weights, hand, radius), 4),
            "p_best": round(p_best, 4),
            "hand_to_truth_m": round(float(np.linalg.norm(hand - truth[:2])), 4),
            "std_m": round(float(np.sqrt(w @ np.sum((points - mean) ** 2, axis=1))), 4),
            "along_std_m": round(float(np.sqrt(w @ along**2)), 4)}


@contextmanager
def _committed(record: dict[str, Any]):
    """Read the belief at every step where the hand closes on the object (the onset of a
    hold: two fingers touching and the hand closed, after a step without)."""
    from emds_lab.experiments.exp1.search_grasp import SearchGraspTask

    build, on_step = SearchGraspTask.build, SearchGraspTask.on_step

    def built(self, cfg, rng):
        parts = build(self, cfg, rng)
        record["plant"] = parts.plant
        record["commits"], record["was_holding"] = [], False
        return parts

    def stepped(self, step, parts):
        on_step(self, step, parts)
        holding = step.extra["finger_contacts"] >= 2 and step.extra["finger_closure"] >= 0.3
        if holding and not record["was_holding"]:
            truth = np.asarray(record["plant"].world.object_poses(), dtype=float)[0, :3]
            hand = np.asarray(step.obs.x[:2], dtype=float)
            record["commits"].append(
                {"t": round(float(step.obs.t), 3), "h": round(float(parts.ds.h(step.s)), 3)}
                | read_belief(step.belief.particles, step.belief.weights, hand, truth,
                              2.0 * self.tolerance))
        record["was_holding"] = holding

    with patch.object(SearchGraspTask, "build", built), \
            patch.object(SearchGraspTask, "on_step", stepped):
        yield


def _trial(job: tuple) -> dict[str, Any]:
    from emds_lab.tasks.runner import run_task

    obj, condition, seed = job
    cfg = compose_trial([f"object={obj}", f"seed={seed}", f"condition={condition}"], log=False)
    record: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp, _committed(record):
        metrics = run_task(cfg, Path(tmp)).metrics
    commits = record.get("commits", [])
    return {"object": obj, "condition": condition, "seed": seed,
            "grasped": bool(metrics["grasped"]), "failure": metrics["failure"],
            "time_to_estimate": metrics["time_to_estimate"],
            "time_to_reach": metrics["time_to_reach"], "n_commits": len(commits),
            "committed": bool(commits), "first": commits[0] if commits else None,
            "last": commits[-1] if commits else None}


def _r(x: float) -> float:
    return round(float(x), 3)


def _forecast(done: list[dict], failed: list[dict], which: str) -> dict[str, Any]:
    reads = [r[which] for r in done]
    return {
        "forecast_failures_here": _r(sum(1.0 - x["p_here"] for x in reads)),
        "forecast_failures_best": _r(sum(1.0 - x["p_best"] for x in reads)),
        "p_here_median": _r(np.median([x["p_here"] for x in reads])) if reads else None,
        "p_best_median": _r(np.median([x["p_best"] for x in reads])) if reads else None,
        "p_best_of_failures": sorted(r[which]["p_best"] for r in failed if r["committed"]),
        "t_median_s": _r(np.median([x["t"] for x in reads])) if reads else None,
        "h_median": _r(np.median([x["h"] for x in reads])) if reads else None,
        "along_std_median_m": _r(np.median([x["along_std_m"] for x in reads]))
        if reads else None}


def summarise(rows: list[dict]) -> dict[str, Any]:
    """Per object and condition: failures counted beside those the belief forecast, at the
    hand's first closing on the object (``first``) and at its last (``last``, the hold the
    trial ended in, or the last before it let go).

    ``forecast_failures_here`` and ``forecast_failures_best`` sum ``1 - p_here`` and
    ``1 - p_best`` over the trials that closed on the object (a trial that never did
    cannot have been forecast and is counted in ``never_committed``).
    """
    out: dict[str, Any] = {}
    for obj in sorted({r["object"] for r in rows}):
        entry = {}
        for condition in CONDITIONS:
            cell = [r for r in rows if r["object"] == obj and r["condition"] == condition]
            if not cell:
                continue
            done = [r for r in cell if r["committed"]]
            failed = [r for r in cell if not r["grasped"]]
            entry[condition] = {
                "n": len(cell), "grasped": len(cell) - len(failed), "failed": len(failed),
                "failed_committed": sum(r["committed"] for r in failed),
                "never_committed": len(cell) - len(done),
                "more_than_one_commit": sum(r["n_commits"] > 1 for r in cell),
                "first": _forecast(done, failed, "first"),
                "last": _forecast(done, failed, "last")}
        out[obj] = entry
    return out


#: The columns of a results page's per-trial CSV that :func:`check_against` reads.
CSV_COLUMNS = ("object", "condition", "seed", "grasped")


def read_outcomes(csv_path: str | Path) -> dict[tuple[str, str, int], bool]:
    """``(object, condition, seed) -> grasped`` from a results page's per-trial CSV.

    Raises
    ------
    ValueError
        A missing or unreadable file, a missing column, or a seed that is not an integer
        or a ``grasped`` that is not True / False (the message names the file and row).
    """
    path = Path(csv_path)
    try:
        with open(path, newline="") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in CSV_COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise ValueError(f"{path}: no column {', '.join(missing)} (expected the "
                                 f"columns {', '.join(CSV_COLUMNS)} of a results page's CSV)")
            out = {}
            for line, row in enumerate(reader, start=2):
                grasped = str(row["grasped"]).strip().lower()
                if grasped not in ("true", "false"):
                    raise ValueError(f"{path}, line {line}: grasped={row['grasped']!r}; "
                                     "expected True or False")
                try:
                    key = (row["object"], row["condition"], int(row["seed"]))
                except (TypeError, ValueError):
                    raise ValueError(f"{path}, line {line}: seed={row['seed']!r}; expected "
                                     "an integer") from None
                out[key] = grasped == "true"
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise ValueError(f"{path}: cannot be read as a CSV ({err})") from None
    return out


def check_against(rows: list[dict], csv_path: str | Path) -> dict[str, Any]:
    """Compare the trials' outcomes with a results page's per-trial CSV (mode attractor)."""
    page = read_outcomes(csv_path)
    differ = []
    for r in rows:
        other = page.get((r["object"], r["condition"], int(r["seed"])))
        if other is None:
            differ.append([r["object"], r["condition"], r["seed"], "not in the CSV"])
        elif other != r["grasped"]:
            differ.append([r["object"], r["condition"], r["seed"], "grasped"])
    return {"csv": str(csv_path), "n_compared": len(rows), "outcomes_differ": differ}


def run(quick: bool = False, seeds: tuple[int, int] | None = None, drill_seeds: int = 60,
        other_seeds: int = 30, jobs: int = 2, check_csv: str | None = None) -> dict[str, Any]:
    """The trials and their summary; ``quick``: one EMDS drill trial (dev seed 0)."""
    from joblib import Parallel, delayed

    if check_csv is not None:
        read_outcomes(check_csv)  # a bad file fails now, not after the trials
    if quick:
        work = [("drill", "emds", 0)]
    elif seeds is not None:
        work = [(o, c, s) for o in OBJECTS for c in CONDITIONS for s in range(*seeds)]
    else:
        work = [(o, c, s) for o in OBJECTS for c in CONDITIONS
                for s in range(drill_seeds if o == "drill" else other_seeds)]
    rows = Parallel(n_jobs=jobs, backend="loky")(delayed(_trial)(job) for job in work)
    out: dict[str, Any] = {
        "seeds": {"all": list(seeds)} if seeds is not None else
        {"drill": [0, 0 if quick else drill_seeds - 1], "cylinder_cross": [0, other_seeds - 1]},
        "summary": summarise(rows), "trials": rows}
    if check_csv is not None:
        out["check"] = check_against(rows, check_csv)
    return out
