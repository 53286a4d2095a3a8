"""The Experiment 1 metrics as docs/experiments.md defines them, on constructed trajectories."""

import numpy as np
import pytest

from emds_lab.experiments.exp1.metrics import failure_reason, time_within_to_end, trial_metrics
from emds_lab.tasks.loop import Trajectory

T = 301  # 3 s at 100 Hz


def _traj(estimate_error, reach_3d, reach_xy=None, finger_contacts=None, closure=None,
          contact_links=None, x=None):
    t = np.linspace(0.0, 3.0, T)
    n = np.ones(T)
    reach_xy = reach_3d if reach_xy is None else reach_xy
    extra = {"estimate_error": np.asarray(estimate_error, float) * n,
             "reach_distance_3d": np.asarray(reach_3d, float) * n,
             "reach_distance": np.asarray(reach_xy, float) * n,
             "finger_contacts": (np.zeros(T) if finger_contacts is None else finger_contacts * n),
             "finger_closure": (np.zeros(T) if closure is None else closure * n),
             "contact_links": (np.zeros(T) if contact_links is None else contact_links * n),
             "filter_updated": np.zeros(T), "filter_update_s": np.zeros(T)}
    if x is None:
        x = np.column_stack([np.linspace(0.4, 0.6, T), np.zeros(T), np.full(T, 0.8)])
    z = np.zeros((T, 3))
    return Trajectory(t, x, z, z, np.zeros((T, 1)), np.zeros(T), z, extra)


def test_time_to_estimate_is_when_it_stays_within():
    err = np.full(T, 0.05)
    err[50:80] = 0.01   # first crossing at 0.5 s, then out again
    err[200:] = 0.005   # in for good from 2.0 s
    m = trial_metrics(_traj(err, np.full(T, 0.1)))
    assert m["time_to_estimate_first"] == pytest.approx(0.5)
    assert m["time_to_estimate"] == pytest.approx(2.0)
    assert not m["estimated_at_start"]
    err[-1] = 0.02  # out at the end: never estimated
    assert trial_metrics(_traj(err, np.full(T, 0.1)))["time_to_estimate"] is None


def test_prior_within_tolerance_is_flagged():
    m = trial_metrics(_traj(np.full(T, 0.01), np.full(T, 0.1)))
    assert m["estimated_at_start"] and m["time_to_estimate"] == 0.0


def test_reach_is_3d_not_horizontal():
    # over the object (horizontal 0) but 25 cm above its grasp point: not reached
    m = trial_metrics(_traj(np.full(T, 0.05), np.full(T, 0.25), reach_xy=np.zeros(T)))
    assert m["time_to_reach"] is None
    r3 = np.linspace(0.1, 0.0, T)
    m = trial_metrics(_traj(np.full(T, 0.05), r3, reach_xy=np.zeros(T)))
    assert m["time_to_reach"] == pytest.approx(3.0 * (1 - 0.015 / 0.1), abs=0.02)


def test_failure_reasons():
    still = np.tile([0.6, 0.0, 0.8], (T, 1))
    grasp = dict(finger_contacts=3.0, closure=0.9)
    ok = _traj(np.full(T, 0.005), np.full(T, 0.005), **grasp)
    assert failure_reason(ok) is None and trial_metrics(ok)["grasped"]
    fingers = np.full(T, 3.0)
    fingers[-50:] = 1.0
    slipped = _traj(np.full(T, 0.005), np.full(T, 0.005), finger_contacts=fingers, closure=0.9)
    assert failure_reason(slipped) == "slipped"
    err = np.full(T, 0.005)
    err[-10:] = 0.03
    assert failure_reason(_traj(err, np.full(T, 0.05))) == "estimate_lost"
    blocked = _traj(np.full(T, 0.03), np.full(T, 0.07), contact_links=1.0, x=still)
    assert failure_reason(blocked) == "blocked"
    # held, but 5 cm from the object's grasp point (round the drill's body, off its centre)
    elsewhere = _traj(np.full(T, 0.05), np.full(T, 0.05), contact_links=4.0, x=still, **grasp)
    assert failure_reason(elsewhere) == "held_elsewhere"
    m = trial_metrics(blocked)
    assert not m["grasped"] and m["failure"] == "blocked"
    assert failure_reason(_traj(np.full(T, 0.03), np.full(T, 0.07))) == "timed_out"


def test_time_within_to_end_edges():
    t = np.arange(4.0)
    assert time_within_to_end(t, np.array([True, True, True, True])) == 0.0
    assert time_within_to_end(t, np.array([False, True, False, True])) == 3.0
    assert time_within_to_end(t, np.array([True, True, True, False])) is None
