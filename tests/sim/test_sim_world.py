"""World, robot loading and determinism."""

import math

import numpy as np
import pybullet as p
import pytest

from emds_lab.sim.robot import END_EFFECTORS, joint_positions, load_robot, sync_configuration
from emds_lab.sim.world import ObjectConfig, World, WorldConfig, draw_object_pose
from emds_lab.types import Plant

from .helpers import make_plant, run


def test_hand_robot_structure():
    with World(WorldConfig(objects=[])) as world:
        robot = world.robot
        assert len(robot.arm_joints) == 7 and robot.arm_joints == tuple(range(7))
        assert len(robot.fingers) == 3 and all(len(f) == 2 for f in robot.fingers)
        assert set(robot.tactile_links) == set(END_EFFECTORS["hand"].tactile_links)
        assert len(robot.tactile_links) == 7  # palm + 6 phalanges
        assert robot.n_dof == 13
        c = world.client_id
        info = p.getJointInfo(robot.body_id, robot.ft_joint, physicsClientId=c)
        assert info[1] == b"wrist_ft_joint" and info[2] == p.JOINT_FIXED
        # palm about 10 cm wide: AABB of the palm link
        lo, hi = p.getAABB(robot.body_id, robot.palm_link, physicsClientId=c)
        widths = sorted(np.subtract(hi, lo))
        assert 0.08 <= widths[-1] <= 0.12
        assert p.getNumBodies(physicsClientId=c) == 3  # plane, table, robot: no extra bodies


def test_sync_configuration_reproduces_link_poses():
    a, b = p.connect(p.DIRECT), p.connect(p.DIRECT)
    try:
        ra, rb = load_robot(a, "hand"), load_robot(b, "hand")
        rng = np.random.default_rng(3)
        q = joint_positions(a, ra) + rng.uniform(-0.3, 0.3, ra.n_dof)
        sync_configuration(a, ra, q)
        sync_configuration(b, rb, q)
        assert np.allclose(joint_positions(b, rb), q)
        for link in ra.tactile_links.values():
            pa = p.getLinkState(ra.body_id, link, computeForwardKinematics=1, physicsClientId=a)
            pb = p.getLinkState(rb.body_id, link, computeForwardKinematics=1, physicsClientId=b)
            assert np.allclose(pa[4], pb[4]) and np.allclose(pa[5], pb[5])
        with pytest.raises(ValueError, match="movable joints"):
            sync_configuration(b, rb, q[:7])
    finally:
        p.disconnect(a)
        p.disconnect(b)


def test_draw_object_pose_is_uniform_in_the_box_and_seeded():
    rng = np.random.default_rng(0)
    poses = np.array([draw_object_pose(rng, (0.6, 0.0)) for _ in range(2000)])
    assert np.all(np.abs(poses[:, 0] - 0.6) <= 0.1) and np.all(np.abs(poses[:, 1]) <= 0.1)
    assert np.all(np.abs(poses[:, 2]) <= math.pi / 2)
    # uniform: each coordinate fills its interval, mean near the centre
    assert np.ptp(poses[:, 2]) > 0.95 * math.pi
    assert abs(poses[:, 0].mean() - 0.6) < 0.01
    again = draw_object_pose(np.random.default_rng(0), (0.6, 0.0))
    assert np.array_equal(again, poses[0])


def test_world_places_objects_from_the_generator():
    config = WorldConfig(objects=[ObjectConfig("cylinder"), ObjectConfig("drill", fixed=False)])
    with World(config, rng=np.random.default_rng(5)) as w1, World(
        config, rng=np.random.default_rng(5)
    ) as w2:
        poses = w1.object_poses()
        assert poses.shape == (2, 3)
        assert np.array_equal(poses, w2.object_poses())
        assert np.all(np.abs(poses[:, :2] - (0.6, 0.0)) <= 0.1)
        w1.set_object_pose(0, (0.5, 0.05, -0.4))
        assert np.allclose(w1.object_poses()[0], (0.5, 0.05, -0.4))
        frames = w1.link_world_poses()
        assert {"palm", "thumb_distal", "lbr_iiwa_link_0"} <= set(frames)


def test_unknown_world_keys_are_named():
    with pytest.raises(ValueError, match="tabel_height"):
        WorldConfig.from_dict({"tabel_height": 0.7})
    with pytest.raises(ValueError, match="end_effector"):
        World(WorldConfig(end_effector="gripper", objects=[]))


def test_same_commands_give_identical_states():
    plants = [make_plant("hand", [ObjectConfig("cross", pose=(0.6, 0.0, 0.3))]) for _ in range(2)]
    try:
        assert isinstance(plants[0], Plant)
        histories = []
        for plant in plants:
            plant.reset(np.array([0.6, -0.15, 0.75]))
            obs = run(plant, (0.0, 0.05, -0.02), 1.5, attractor=np.array([0.6, 0.0, 0.72]))
            histories.append(np.array([np.concatenate([o.x, o.xdot, o.extra["q"]]) for o in obs]))
            assert any(o.contacts for o in obs)  # the run touches the cross
        assert np.array_equal(histories[0], histories[1])
    finally:
        for plant in plants:
            plant.close()


def test_reset_puts_the_grasp_point_at_x0():
    plant = make_plant("probe")
    try:
        x0 = np.array([0.55, 0.1, 0.8])
        obs = plant.reset(x0)
        assert obs.t == 0.0
        assert np.linalg.norm(obs.x - x0) < 0.005
        assert np.linalg.norm(obs.xdot) < 0.005
        with pytest.raises(ValueError, match="not reachable"):
            plant.reset(np.array([2.0, 0.0, 0.8]))
    finally:
        plant.close()


def test_a_movable_object_is_pushed_and_a_fixed_one_is_not():
    objects = [ObjectConfig("cylinder", pose=(0.6, 0.0, 0.0), fixed=False)]
    plant = make_plant("probe", objects)
    try:
        plant.reset(np.array([0.6, -0.12, 0.7]))  # probe tip beside the cylinder, low
        before = plant.ground_truth().object_poses[0].copy()
        obs = run(plant, (0.0, 0.05, 0.0), 3.0)
        after = plant.ground_truth().object_poses[0]
        assert after[1] - before[1] > 0.02  # pushed along +y
        assert max(np.linalg.norm(o.wrench[:3]) for o in obs) > 0.5
    finally:
        plant.close()
    plant = make_plant("probe", [ObjectConfig("cylinder", pose=(0.6, 0.0, 0.0))])
    try:
        plant.reset(np.array([0.6, -0.12, 0.7]))
        run(plant, (0.0, 0.05, 0.0), 2.0)
        assert np.allclose(plant.ground_truth().object_poses[0], (0.6, 0.0, 0.0))
    finally:
        plant.close()
