"""The cloned world predicts the main world's contacts; culling and query modes are exact."""

import numpy as np
import pybullet as p
import pytest

from emds_lab.estimation.likelihood import LikelihoodParams, log_likelihood
from emds_lab.estimation.measurement import aggregate_contacts
from emds_lab.sim.clone import CloneConfig, CloneWorld, object_bounding_sphere
from emds_lab.sim.objects import get_object_spec

from .touch_world import NOMINAL_XY, TABLE_HEIGHT, Touch

TRUE_POSES = {
    "cylinder": (0.62, -0.03, 0.4),
    "cross": (0.57, 0.04, -0.9),
    "drill": (0.64, 0.02, 1.1),
}
TOUCHES = [(0.0, 0.0, 0.10), (90.0, 0.0, 0.12), (-45.0, 0.02, 0.08)]  # direction, dy, height


def _touch_observations(main, true_pose):
    for ang, dy, height in TOUCHES:
        obs = list(main.approach(Touch((true_pose[0], true_pose[1] + dy), ang, height)))[-1]
        yield obs
        main.retreat()


@pytest.mark.parametrize("name", sorted(TRUE_POSES))
def test_clone_agrees_with_main_world_at_true_pose(make_worlds, name):
    true_pose = TRUE_POSES[name]
    main, clone = make_worlds(name, true_pose)
    far_pose = np.array(true_pose) + [0.06, -0.05, 0.0]
    params = LikelihoodParams()
    n_touch_links = 0
    for obs in _touch_observations(main, true_pose):
        sensed = aggregate_contacts(obs.contacts, clone.link_names)
        assert sensed.in_contact.any(), "the scripted approach should end in contact"
        clone.sync(obs.extra["q"])
        pred = clone.measure(np.array([true_pose, far_pose]))
        d_true = pred.distance[0]
        # every sensed link is predicted in contact (TactileSensor keeps points <= 1 mm)
        assert np.all(d_true[sensed.in_contact] <= 1.5e-3)
        # every link predicted to penetrate is sensed
        assert np.all(sensed.in_contact[d_true < -5e-4])
        # same place and same normal
        touched = sensed.in_contact
        gap = np.linalg.norm(pred.point_on_link[0, touched] - sensed.position[touched], axis=1)
        assert np.all(gap < 3e-3)
        cos = np.sum(pred.normal[0, touched] * sensed.normal[touched], axis=1)
        assert np.all(cos > 0.95)
        n_touch_links += int(touched.sum())
        # the far pose disagrees: its predicted contact links differ from the sensed ones
        far_contact = pred.distance[1] <= 1.5e-3
        assert not np.array_equal(far_contact, sensed.in_contact)
        log_l = log_likelihood(pred, sensed, params, clone.query_distance)
        assert log_l[0] > log_l[1] + 3.0
    assert n_touch_links >= len(TOUCHES)


def test_culling_and_query_modes_give_the_same_answer(make_worlds):
    true_pose = TRUE_POSES["cross"]
    main, clone = make_worlds("cross", true_pose)
    obs = list(main.approach(Touch(true_pose[:2], 0.0, 0.12)))[-1]
    spec = main.object_spec
    base = (0.0, 0.0, TABLE_HEIGHT)
    others = {
        "nocull": CloneWorld(
            spec, TABLE_HEIGHT, base_position=base, config=CloneConfig(cull=False)
        ),
        "robot_links": CloneWorld(
            spec, TABLE_HEIGHT, base_position=base, config=CloneConfig(query="robot_links")
        ),
    }
    rng = np.random.default_rng(5)
    n = 600
    particles = np.column_stack(
        [NOMINAL_XY[0] + rng.uniform(-0.3, 0.3, n), rng.uniform(-0.3, 0.3, n),
         rng.uniform(-np.pi, np.pi, n)]
    )
    try:
        clone.sync(obs.extra["q"])
        ref = clone.measure(particles)
        assert 0 < ref.n_evaluated < n  # some particles are skipped, some are not
        assert np.isfinite(ref.distance).any()
        for world in others.values():
            world.sync(obs.extra["q"])
        full = others["nocull"].measure(particles)
        assert full.n_evaluated == n
        np.testing.assert_array_equal(ref.distance, full.distance)
        np.testing.assert_array_equal(ref.normal, full.normal)
        # skipped particles really have nothing within reach
        assert not np.isfinite(full.distance[~ref.evaluated]).any()
        links = others["robot_links"].measure(particles)
        np.testing.assert_array_equal(np.isfinite(links.distance), np.isfinite(ref.distance))
        finite = np.isfinite(ref.distance)
        assert np.max(np.abs(links.distance[finite] - ref.distance[finite])) < 1e-5
    finally:
        for world in others.values():
            world.close()


def test_hand_copy_follows_the_robot(make_worlds):
    main, clone = make_worlds("cylinder", TRUE_POSES["cylinder"])
    rng = np.random.default_rng(2)
    c = clone.client_id
    for _ in range(3):
        q = clone.robot.rest_posture + rng.uniform(-0.3, 0.3, 7)
        q_all = np.concatenate([q, rng.uniform(0.0, 1.2, len(clone.robot.finger_joints))])
        clone.sync(q_all)
        for col, name in enumerate(clone.link_names):
            robot_box = np.array(p.getAABB(clone.robot.body_id, clone.robot.tactile_links[name],
                                           physicsClientId=c))
            copy_box = np.array(p.getAABB(clone._query_body, clone._query_links[col],
                                          physicsClientId=c))
            assert np.max(np.abs(robot_box - copy_box)) < 1e-6


def test_object_bounding_sphere_contains_the_object():
    for name in TRUE_POSES:
        spec = get_object_spec(name)
        centre, radius = object_bounding_sphere(spec)
        c = p.connect(p.DIRECT)
        try:
            from emds_lab.sim.objects import create_object_body

            body = create_object_body(c, spec, (0.0, 0.0, 0.0), 0.0)
            lo, hi = (np.array(v) for v in p.getAABB(body, -1, physicsClientId=c))
            # the object's AABB corners may stick out of the sphere, but its
            # closest-point distance from the sphere centre cannot exceed the radius
            probe = p.createCollisionShape(p.GEOM_SPHERE, radius=1e-3, physicsClientId=c)
            for direction in np.random.default_rng(0).normal(size=(40, 3)):
                direction /= np.linalg.norm(direction)
                where = list(centre + direction * (radius + 0.05))
                pts = p.getClosestPoints(body, -1, 10.0, collisionShapeB=probe,
                                         collisionShapePositionB=where, physicsClientId=c)
                assert min(pt[8] for pt in pts) >= 0.05 - 1e-3 - 1e-6
            assert radius < 0.6 * np.linalg.norm(hi - lo) + 0.05
        finally:
            p.disconnect(c)
