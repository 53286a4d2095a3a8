"""The Experiment 1 metrics of a trial, from its Trajectory alone.

:func:`trial_metrics` gives the times to estimate and to reach, whether the trial ended
grasped (:func:`grasp_holds`) and, if not, why (:func:`failure_reason`): the keys of
``metrics.json`` (:data:`METRIC_KEYS`) that the results page compares across conditions.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from emds_lab.tasks.loop import Trajectory, first_time

#: Keys of metrics.json written by
#: :meth:`emds_lab.experiments.exp1.search_grasp.SearchGraspTask.metrics`.
METRIC_KEYS = ("time_to_estimate", "time_to_estimate_first", "estimated_at_start",
               "time_to_reach", "grasped", "failure", "n_contacts", "n_filter_updates",
               "final_estimate_error", "final_reach_distance", "n_lifts", "duration",
               "path_length")
#: Why a trial did not end grasped (``failure`` metric; None when grasped).
FAILURES = ("slipped", "estimate_lost", "held_elsewhere", "blocked", "timed_out")


def grasp_holds(extra: dict[str, np.ndarray], tolerance: float = 0.015) -> np.ndarray:
    """Per step: contacts on >= 2 fingers, fingers closed (closure >= 0.3) and the grasp
    point within 2 ``tolerance`` of the object (horizontally). Shape (T,) of bool."""
    return ((extra["finger_contacts"] >= 2) & (extra["finger_closure"] >= 0.3)
            & (extra["reach_distance"] <= 2 * tolerance))


def time_within_to_end(t: np.ndarray, within: np.ndarray) -> float | None:
    """The first time from which ``within`` holds at every later step, or None.

    Parameters
    ----------
    t : array, shape (T,)
    within : array of bool, shape (T,)
    """
    if within.size == 0 or not within[-1]:
        return None
    outside = np.flatnonzero(~within)
    return float(t[0] if outside.size == 0 else t[outside[-1] + 1])


def failure_reason(traj: Trajectory, tolerance: float = 0.015, window_s: float = 3.0,
                   still_m: float = 0.01) -> str | None:
    """Why a trial did not end grasped, or None if it did.

    In this order: ``slipped`` (the grasp held at some step but not at the end);
    ``estimate_lost`` (the estimate came within ``tolerance`` and is outside it at the
    end); ``held_elsewhere`` (at the end the fingers hold the object, two touching and the
    hand closed, but the grasp point is farther than 2 ``tolerance`` from the object's:
    e.g. round the drill's body, whose contacts do not say where along it the hand is);
    ``blocked`` (over the last ``window_s`` the grasp point moved less than
    ``still_m`` while touching, without having reached); ``timed_out`` (still going).
    """
    ex = traj.extra
    holds = grasp_holds(ex, tolerance)
    if holds[-1]:
        return None
    if holds.any():
        return "slipped"
    err = ex["estimate_error"]
    if np.any(err <= tolerance) and err[-1] > tolerance:
        return "estimate_lost"
    if ex["finger_contacts"][-1] >= 2 and ex["finger_closure"][-1] >= 0.3:
        return "held_elsewhere"
    last = traj.t >= traj.t[-1] - window_s
    moved = float(np.ptp(traj.x[last, :3], axis=0).max()) if last.any() else np.inf
    touching = float(np.mean(ex["contact_links"][last] > 0)) if last.any() else 0.0
    reached = np.any(ex.get("reach_distance_3d", ex["reach_distance"]) <= tolerance)
    if moved < still_m and touching > 0.5 and not reached:
        return "blocked"
    return "timed_out"


def trial_metrics(traj: Trajectory, tolerance: float = 0.015) -> dict[str, Any]:
    """The Experiment 1 metrics of a trial, from its Trajectory alone.

    ``time_to_estimate``: the first time from which the filter mean stays within
    ``tolerance`` of the true position (horizontal) to the end of the trial;
    ``time_to_estimate_first``: the first time it comes within; ``estimated_at_start``:
    the prior's mean already was (such trials say nothing about the search and are
    reported apart). ``time_to_reach``: first time the grasp point is within ``tolerance``
    of the object's grasp point in 3-D (its position at the grasp height). All times None
    if never. ``grasped``: at the end, :func:`grasp_holds`. ``failure``:
    :func:`failure_reason`. ``n_contacts``: contact onsets (steps where the set of
    touching links grows from empty). ``n_filter_updates``.
    """
    ex = traj.extra
    onsets = _onsets(ex["contact_links"])
    end = {k: v[-1] for k, v in ex.items()}
    estimated = ex["estimate_error"] <= tolerance
    reach = ex["reach_distance_3d"] if "reach_distance_3d" in ex else ex["reach_distance"]
    failure = failure_reason(traj, tolerance)
    return {
        "time_to_estimate": time_within_to_end(traj.t, estimated),
        "time_to_estimate_first": first_time(traj.t, estimated),
        "estimated_at_start": bool(estimated[0]),
        "time_to_reach": first_time(traj.t, reach <= tolerance),
        "grasped": failure is None,
        "failure": failure,
        "n_contacts": onsets,
        "n_filter_updates": int(np.nansum(ex["filter_updated"])),
        "final_estimate_error": float(end["estimate_error"]),
        "final_reach_distance": float(end["reach_distance"]),
        "filter_time_s": float(np.nansum(ex["filter_update_s"])),
        "n_lifts": _onsets(ex["lifting"]) if "lifting" in ex else 0,
    }


def _onsets(flag: np.ndarray) -> int:
    """How many times a 0/1 series switches on (a first 1 counts), shape (T,)."""
    on = np.asarray(flag) > 0
    return int(on[0]) + int(np.count_nonzero(on[1:] & ~on[:-1])) if on.size else 0
