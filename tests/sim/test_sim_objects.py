"""Objects as data, their bodies and their collision shapes."""

import math

import numpy as np
import pybullet as p
import pytest

import emds_lab.sim  # noqa: F401  (quiet pybullet import)
from emds_lab.sim.objects import (
    BUILTIN_OBJECTS,
    ObjectSpec,
    create_collision_shape,
    create_object_body,
    get_object_spec,
)


@pytest.fixture
def client():
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(cid)


def _probe_sphere(cid, radius, position):
    shape = p.createCollisionShape(p.GEOM_SPHERE, radius=radius, physicsClientId=cid)
    return p.createMultiBody(0.0, shape, -1, list(position), physicsClientId=cid)


def test_builtins_have_the_described_parts():
    cylinder, cross, drill = (get_object_spec(n) for n in ("cylinder", "cross", "drill"))
    assert [pr.kind for pr in cylinder.primitives] == ["cylinder"]
    radius, height = cylinder.primitives[0].dimensions
    assert 0.03 <= radius <= 0.05 and 0.15 <= height <= 0.25
    kinds = [pr.kind for pr in cross.primitives]
    assert kinds.count("cylinder") == 2 and kinds.count("sphere") == 5
    assert {"box", "cylinder"} <= {pr.kind for pr in drill.primitives}
    assert math.isclose(cylinder.height(), height)


def test_unknown_name_lists_the_valid_ones():
    with pytest.raises(KeyError) as err:
        get_object_spec("teapot")
    for name in BUILTIN_OBJECTS:
        assert name in str(err.value)


@pytest.mark.parametrize("name", sorted(BUILTIN_OBJECTS))
def test_collision_shape_distance_matches_geometry(client, name):
    """A sphere straight above the object: distance = gap to the object's top."""
    spec = get_object_spec(name)
    shape = create_collision_shape(client, spec)
    radius = 0.01
    x, y, yaw, table = 0.3, -0.2, 0.7, 0.5
    top = table + spec.height()
    # above the footprint centre every built-in has its highest point
    sphere = _probe_sphere(client, radius, (x, y, top + 0.05))
    quat = p.getQuaternionFromEuler([0, 0, yaw])
    points = p.getClosestPoints(
        bodyA=sphere, bodyB=-1, distance=0.2, collisionShapeB=shape,
        collisionShapePositionB=[x, y, table], collisionShapeOrientationB=quat,
        physicsClientId=client,
    )
    assert points, f"{name}: no closest point found"
    distance = min(pt[8] for pt in points)
    assert distance == pytest.approx(0.05 - radius, abs=2e-3)
    # a far pose gives no point within range
    far = p.getClosestPoints(
        bodyA=sphere, bodyB=-1, distance=0.02, collisionShapeB=shape,
        collisionShapePositionB=[x + 1.0, y, table], collisionShapeOrientationB=quat,
        physicsClientId=client,
    )
    assert far == ()


@pytest.mark.parametrize("name", sorted(BUILTIN_OBJECTS))
def test_body_frame_is_the_footprint_centre(client, name):
    spec = get_object_spec(name)
    body = create_object_body(client, spec, (0.4, 0.1, 0.3), table_height=0.6, fixed=True)
    pos, quat = p.getBasePositionAndOrientation(body, physicsClientId=client)
    assert np.allclose(pos, (0.4, 0.1, 0.6))
    assert p.getEulerFromQuaternion(quat)[2] == pytest.approx(0.3)
    lo, hi = p.getAABB(body, -1, physicsClientId=client)
    assert lo[2] == pytest.approx(0.6, abs=3e-3)  # stands on the table top
    assert hi[2] == pytest.approx(0.6 + spec.height(), abs=3e-3)
    movable = create_object_body(client, spec, (0.0, 0.0, 0.0), 0.6, fixed=False)
    assert p.getDynamicsInfo(movable, -1, physicsClientId=client)[0] == pytest.approx(spec.mass)


def test_cross_is_not_convex(client):
    """A point inside the convex hull (between the top and the bar-end spheres) is outside."""
    spec = get_object_spec("cross")
    shape = create_collision_shape(client, spec)
    sphere = _probe_sphere(client, 0.005, (0.05, 0.0, 0.19))
    points = p.getClosestPoints(
        bodyA=sphere, bodyB=-1, distance=0.1, collisionShapeB=shape,
        collisionShapePositionB=[0, 0, 0], collisionShapeOrientationB=[0, 0, 0, 1],
        physicsClientId=client,
    )
    assert min(pt[8] for pt in points) > 0.01


def test_from_dict_builds_and_validates():
    spec = ObjectSpec.from_dict(
        {
            "name": "post",
            "primitives": [
                {"kind": "box", "size": [0.1, 0.1, 0.3], "position": [0, 0, 0.15]},
                {"kind": "sphere", "radius": 0.05, "position": [0, 0, 0.3]},
                {"kind": "cylinder", "radius": 0.02, "height": 0.1, "rpy": [0, 1.5708, 0]},
            ],
            "mass": 2.0,
        }
    )
    assert spec.mass == 2.0 and len(spec.primitives) == 3
    assert spec.height() == pytest.approx(0.35)
    bad = [
        ({"name": "x", "primitives": [{"kind": "cone", "radius": 1}]}, "kind"),
        ({"name": "x", "primitives": [{"kind": "sphere"}]}, "radius"),
        ({"name": "x", "primitives": [{"kind": "box", "size": [1, 1]}]}, "size"),
        ({"name": "x", "primitives": [{"kind": "sphere", "radius": 0.1, "colour": 1}]}, "colour"),
        ({"name": "x", "primitives": []}, "primitives"),
        ({"name": "x", "primitives": [{"kind": "sphere", "radius": -1}]}, "positive"),
        ({"name": "x", "primitives": [{"kind": "sphere", "radius": 1}], "weight": 1}, "weight"),
    ]
    for data, word in bad:
        with pytest.raises(ValueError, match=word):
            ObjectSpec.from_dict(data)
