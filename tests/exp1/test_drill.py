"""Real drill trials (PyBullet, particle filter, shipped GP h_s) at development seeds that
failed before the wrist turned and the un-blocking rule existed (seeds 5 and 19: both
`blocked` on main, commit 39bf629 / 3f74527)."""

import numpy as np
from hydra import compose, initialize_config_dir

from emds_lab.paths import CONF_DIR
from emds_lab.tasks.runner import run_task


def _drill(seed: int, *overrides: str):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=[
            "task=search_grasp", "object=drill", "condition=emds", f"seed={seed}",
            "task.plot=false", "task.stop_after_grasp=2.0", "log.enabled=false", *overrides])
    return run_task(cfg, None)


def test_drill_the_wrist_turns_so_the_fingers_straddle_the_body():
    # seed 5: the estimate is right to a few mm, but with the palm at yaw 0 the fingers
    # came down on top of the drill's body (0.26 m up, one finger touching, to the end)
    res = _drill(5)
    m, traj = res.metrics, res.trajectory
    assert m["grasped"] and m["failure"] is None
    yaw = traj.extra["wrist_yaw"]
    # the wrist did not turn while searching (h low), and had turned at the grasp
    assert np.all(np.abs(yaw[traj.h < 0.05]) < 0.05)
    assert abs(yaw[-1]) > 0.3
    # the hand's closing line (measured) ends across the body, within 0.15 rad; with the
    # palm at yaw 0 it was about 1 rad off (the trial's first step)
    error = traj.extra["grasp_line_error"]
    assert error[0] > 0.8 and error[-1] < 0.15


def test_drill_a_hand_blocked_at_the_side_is_lifted_and_then_grasps():
    # seed 19: the hand came to rest with its fingers on the drill, short of its attractor,
    # and stood there, still searching (h ~ 0), for the rest of the trial
    res = _drill(19)
    m, traj = res.metrics, res.trajectory
    assert m["grasped"] and m["failure"] is None and m["n_lifts"] >= 1
    lifted = traj.extra["lifting"] > 0
    first = int(np.flatnonzero(lifted)[0])
    # the lift raised the attractor by 8 cm (at least) while the hand was touching
    assert traj.attractor[first, 2] - traj.attractor[first - 1, 2] >= 0.08 - 1e-9
    assert traj.extra["contact_links"][first] > 0


def test_drill_without_the_lift_the_same_trial_stays_blocked():
    # the wrist alone does not free it: the lift is what does
    off = _drill(19, "task.unblock.enabled=false")
    assert not off.metrics["grasped"] and off.metrics["failure"] == "blocked"
    assert off.metrics["n_lifts"] == 0
