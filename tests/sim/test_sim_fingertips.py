"""The hand's distal phalanges: one capsule each, from the joint to 44 mm."""

import pybullet as p
import pytest

from emds_lab.sim.robot import load_robot

DISTAL = ("thumb_distal", "index_distal", "middle_distal")


@pytest.fixture
def client():
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(cid)


def _distal_shapes(cid: int) -> dict[str, list[tuple]]:
    robot = load_robot(cid)
    link = {name: idx for idx, name in robot.link_names.items()}
    return {name: p.getCollisionShapeData(robot.body_id, link[name], physicsClientId=cid)
            for name in DISTAL}


def _inertial_z(cid: int, name: str) -> float:
    """Shape positions are given in the link's inertial frame; its z in the link frame."""
    robot = load_robot(cid)
    link = {n: idx for idx, n in robot.link_names.items()}[name]
    return p.getDynamicsInfo(robot.body_id, link, physicsClientId=cid)[3][2]


def test_each_distal_phalanx_is_one_capsule_from_its_joint_to_44_mm(client):
    for name, shapes in _distal_shapes(client).items():
        assert len(shapes) == 1, name
        (_, _, geom, (length, radius, _), _, pos, _) = shapes[0]
        assert geom == p.GEOM_CAPSULE, name
        assert radius == pytest.approx(0.009) and length == pytest.approx(0.026)
        # the link frame's z: from the joint (0) to 44 mm
        z = pos[2] + _inertial_z(client, name)
        lo, hi = z - length / 2 - radius, z + length / 2 + radius
        assert (lo, hi) == (pytest.approx(0.0, abs=1e-9), pytest.approx(0.044))
