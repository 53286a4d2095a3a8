"""Passive DS controller: the torque law and its tracking on the simulated iiwa."""

import numpy as np
import pybullet as p
import pytest

from emds_lab.sim.controller import (
    ControllerConfig,
    PassiveDSController,
    damping_matrix,
    orientation_error,
    passive_ds_force,
)
from emds_lab.sim.world import World, WorldConfig

from .helpers import make_plant, run


def test_damping_matrix_eigen_structure():
    rng = np.random.default_rng(1)
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    d = damping_matrix(direction, 130.0, 40.0)
    assert np.allclose(d, d.T)
    assert np.allclose(d @ direction, 130.0 * direction)
    values = np.sort(np.linalg.eigvalsh(d))
    assert np.allclose(values, [40.0, 40.0, 130.0])


def test_force_is_l1_f_at_the_desired_velocity_and_keeps_basis_at_rest():
    f = np.array([0.0, 0.05, 0.0])
    force, e = passive_ds_force(f, f, np.array([1.0, 0.0, 0.0]), 130.0, 60.0)
    assert np.allclose(e, [0, 1, 0])
    assert np.allclose(force, 130.0 * f - 130.0 * f)  # no force when tracking exactly
    force, e2 = passive_ds_force(np.zeros(3), f, e, 130.0, 60.0)
    assert np.allclose(force, 130.0 * f)  # blocked: pushes with l1 |f|
    _, e3 = passive_ds_force(np.zeros(3), np.zeros(3), e2, 130.0, 60.0)
    assert np.array_equal(e3, e2)


def test_orientation_error_is_the_rotation_vector():
    target = p.getQuaternionFromEuler([0.0, 0.0, 0.3])
    current = p.getQuaternionFromEuler([0.0, 0.0, 0.0])
    assert np.allclose(orientation_error(current, target), [0, 0, 0.3], atol=2e-3)
    assert np.allclose(orientation_error(target, target), 0.0)


def test_linear_form_equals_the_published_law():
    """tau = A qdot + b equals J^T F + Jw^T M + g + N^T tau_0 for a random state."""
    cfg = ControllerConfig(damping_across=70.0, null_stiffness=3.0)
    with World(WorldConfig(objects=[])) as world:
        c, robot = world.client_id, world.robot
        ctl = PassiveDSController(c, robot, cfg)
        rng = np.random.default_rng(2)
        q = list(np.asarray(robot.rest_posture) + rng.uniform(-0.2, 0.2, 7)) + [0.1] * 6
        qd = rng.uniform(-0.3, 0.3, 7)
        f = np.array([0.03, -0.02, 0.01])
        for j, value in zip(robot.movable_joints, q):
            p.resetJointState(robot.body_id, j, value, physicsClientId=c)
        ctl.set_desired_velocity(f)
        ctl.update_model(q)
        tau = ctl.torque(qd)
        zeros = [0.0] * robot.n_dof
        lin, ang = p.calculateJacobian(
            robot.body_id, robot.grasp_link, list(robot.grasp_offset), q, zeros, zeros,
            physicsClientId=c,
        )
        jv, jw = np.array(lin)[:, :7], np.array(ang)[:, :7]
        force, _ = passive_ds_force(jv @ qd, f, np.zeros(3), 130.0, 70.0)
        palm = p.getLinkState(robot.body_id, robot.palm_link, physicsClientId=c)[5]
        moment = cfg.rot_stiffness * orientation_error(palm, cfg.orientation) - cfg.rot_damping * (
            jw @ qd
        )
        jac = np.vstack((jv, jw))
        null = np.eye(7) - np.linalg.pinv(jac) @ jac
        tau0 = cfg.null_stiffness * (robot.rest_posture - q[:7]) - cfg.null_damping * qd
        g = np.array(p.calculateInverseDynamics(robot.body_id, q, zeros, zeros, physicsClientId=c))
        expected = jv.T @ force + jw.T @ moment + g[:7] + null.T @ tau0
        assert np.allclose(tau, expected, atol=1e-5)


def test_speed_cap_and_bad_gains():
    with World(WorldConfig(objects=[], end_effector="probe")) as world:
        ctl = PassiveDSController(world.client_id, world.robot)
        ctl.set_desired_velocity([0.3, 0.0, 0.0])
        assert np.linalg.norm(ctl.desired_velocity) == pytest.approx(0.07)
        with pytest.raises(ValueError, match="finite"):
            ctl.set_desired_velocity([np.nan, 0, 0])
    with pytest.raises(ValueError, match="damping_along"):
        ControllerConfig(damping_along=0.0)


@pytest.mark.parametrize("end_effector", ["hand", "probe"])
def test_tracks_5_cm_s_and_holds_still(end_effector):
    """After 0.5 s, |xdot - f| < 5 mm/s at every control step; zero command: < 2 mm/s."""
    plant = make_plant(end_effector)
    try:
        plant.reset(np.array([0.55, -0.15, 0.85]))
        f = np.array([0.0, 0.05, 0.0])
        obs = run(plant, f, 2.5)
        x = np.array([o.x for o in obs])
        measured = np.diff(x, axis=0) / plant.dt  # finite differences of positions
        err = np.linalg.norm(measured[50:] - f, axis=1)
        assert err.max() < 0.005, f"tracking error up to {err.max() * 1e3:.2f} mm/s"
        assert np.linalg.norm(np.mean(measured[50:], axis=0) - f) < 0.002
        # the reported xdot agrees with the positions
        xdot = np.array([o.xdot for o in obs])
        assert np.abs(xdot[50:-1] - measured[50:]).max() < 0.003
        run(plant, np.zeros(3), 0.5)
        held = run(plant, np.zeros(3), 1.0)
        drift = np.linalg.norm(held[-1].x - held[0].x) / 1.0
        assert drift < 0.002, f"drift {drift * 1e3:.2f} mm/s with zero command"
        palm = held[-1].extra["palm_orientation"]
        assert np.linalg.norm(orientation_error(palm, ControllerConfig().orientation)) < 0.05
    finally:
        plant.close()


def test_step_reuses_the_observed_joint_state_bit_for_bit():
    """step() starts from observe()'s joint-state read (no physics step in between); the
    trajectory is the same as re-reading the state, to the bit."""
    paths = []
    for reuse in (True, False):
        plant = make_plant()
        try:
            plant.reset(np.array([0.45, -0.2, 0.8]))
            xs = []
            for k in range(60):
                plant.command(np.array([0.03, 0.02 * np.sin(0.1 * k), -0.01]))
                if not reuse:
                    plant._states = None  # force the re-read
                plant.step()
                xs.append(plant.observe().x)
            paths.append(np.array(xs))
        finally:
            plant.close()
    assert np.array_equal(paths[0], paths[1])
