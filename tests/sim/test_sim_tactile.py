"""Tactile contacts (normal sign) and the wrist force-torque sensor."""

import numpy as np
import pybullet as p

from emds_lab.sim.plant import PlantConfig

from .helpers import TABLE, box_object, make_plant, run

BOX_CENTRE = np.array([0.6, 0.0, TABLE + 0.15])


def test_sideways_press_normals_point_from_object_to_link():
    plant = make_plant("hand", [box_object(0.6, 0.0)])
    try:
        plant.reset(np.array([0.6, -0.14, 0.82]))
        obs = run(plant, (0.0, 0.03, 0.0), 2.0)
        touched = [o for o in obs if o.contacts]
        assert touched, "the hand never touched the box"
        for o in touched:
            for contact in o.contacts:
                assert contact.link in plant.robot.tactile_links
                assert np.linalg.norm(contact.normal) == np.float64(1.0) or np.isclose(
                    np.linalg.norm(contact.normal), 1.0
                )
                # the box's -y face: from object to link is -y
                assert contact.normal @ np.array([0.0, -1.0, 0.0]) > 0.9
                assert (contact.position - BOX_CENTRE) @ contact.normal > 0.0
                assert contact.position[1] <= -0.05 + 2e-3  # on the face, not inside
        assert max(c.force for o in touched for c in o.contacts) > 0.5
    finally:
        plant.close()


def test_press_from_above_gives_upward_normal_and_ignores_the_table():
    plant = make_plant("probe", [box_object(0.6, 0.0)], PlantConfig(tactile_ignore=("table",)))
    try:
        plant.reset(np.array([0.6, 0.0, TABLE + 0.35]))
        obs = run(plant, (0.0, 0.0, -0.03), 2.0)
        contacts = [c for o in obs for c in o.contacts]
        assert contacts
        assert all(c.link == "probe" and c.normal[2] > 0.95 for c in contacts)
        assert all(abs(c.position[2] - (TABLE + 0.3)) < 2e-3 for c in contacts)
    finally:
        plant.close()


def test_wrist_wrench_rises_on_a_push_and_is_zero_in_free_motion():
    plant = make_plant("probe", [box_object(0.6, 0.0)])
    speed = 0.03
    try:
        plant.reset(np.array([0.6, -0.15, TABLE + 0.2]))
        free = run(plant, (0.0, speed, 0.0), 1.0)
        assert not any(o.contacts for o in free)
        free_force = max(np.linalg.norm(o.wrench[:3]) for o in free[20:])
        assert free_force < 0.3, f"free-motion force {free_force:.2f} N"
        pushed = run(plant, (0.0, speed, 0.0), 3.0)
        last = pushed[-1]
        assert last.contacts and np.linalg.norm(last.xdot) < 0.003  # blocked by the box
        force = last.wrench[:3]
        # blocked passive DS pushes with l1 |f| along f; the box pushes back along -y
        expected = 130.0 * speed
        assert force[1] < -0.7 * expected and force[1] > -1.3 * expected, force
        assert abs(force[0]) < 0.3 * expected and abs(force[2]) < 0.3 * expected
        # torque about the sensor origin = r x F, with r from the sensor to the contact
        c, robot = plant.world.client_id, plant.robot
        origin = np.array(p.getLinkState(robot.body_id, robot.palm_link, physicsClientId=c)[4])
        contact = np.mean([k.position for k in last.contacts], axis=0)
        assert np.allclose(last.wrench[3:], np.cross(contact - origin, force), atol=0.05)
    finally:
        plant.close()


def test_wrist_wrench_of_a_known_force_on_a_fingertip():
    """A force applied every physics step on a distal phalanx is read back exactly."""
    plant = make_plant("hand")
    try:
        plant.reset(np.array([0.6, 0.0, 0.9]))
        c, robot, world = plant.world.client_id, plant.robot, plant.world
        link = robot.tactile_links["thumb_distal"]
        force = np.array([1.0, -2.0, 3.0])
        physics_step = world.step

        def pushed_step():
            at = p.getLinkState(robot.body_id, link, computeForwardKinematics=1,
                                physicsClientId=c)[4]
            p.applyExternalForce(robot.body_id, link, force.tolist(), list(at), p.WORLD_FRAME,
                                 physicsClientId=c)
            physics_step()

        world.step = pushed_step
        obs = run(plant, np.zeros(3), 0.5)[-1]
        at = np.array(p.getLinkState(robot.body_id, link, physicsClientId=c)[4])
        origin = np.array(p.getLinkState(robot.body_id, robot.palm_link, physicsClientId=c)[4])
        assert np.allclose(obs.wrench[:3], force, atol=0.02)
        assert np.allclose(obs.wrench[3:], np.cross(at - origin, force), atol=0.005)
    finally:
        plant.close()
