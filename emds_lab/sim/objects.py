"""The objects of the experiments, as data, and how to build them in PyBullet.

Object frame
------------
Every object is described in its own frame ``O``: the origin is the centre of
the object's footprint on the table top, ``z`` points up (normal to the table)
and ``x``/``y`` lie on the table. A planar pose ``(x, y, yaw)`` places ``O`` at
``(x, y, table_height)`` in the world, rotated by ``yaw`` about the world
``z`` axis. Primitives are placed in ``O`` by a local position and a local
orientation (quaternion ``x, y, z, w``); cylinders have their axis along the
primitive's local ``z``.

The three built-in objects follow the paper's Fig. 5(b): a plain
``cylinder``, a non-convex ``cross`` made of two cylinders and five spheres,
and a ``drill`` made of boxes and cylinders (battery, handle, body, chuck).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pybullet as p

PRIMITIVE_KINDS = ("cylinder", "sphere", "box")
_DIM_KEYS = {
    "cylinder": ("radius", "height"),
    "sphere": ("radius",),
    "box": ("size_x", "size_y", "size_z"),
}
_IDENTITY_QUAT = (0.0, 0.0, 0.0, 1.0)
# Quaternion turning a primitive's z axis onto the object's x axis.
_Z_TO_X = (0.0, math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4))


@dataclass(frozen=True)
class Primitive:
    """One convex piece of an object.

    Attributes
    ----------
    kind : {"cylinder", "sphere", "box"}
    dimensions : tuple of float
        ``(radius, height)`` for a cylinder (axis along local z),
        ``(radius,)`` for a sphere, ``(size_x, size_y, size_z)`` (full
        lengths) for a box. Metres.
    position : tuple of float, shape (3,)
        Centre of the primitive in the object frame.
    orientation : tuple of float, shape (4,)
        Orientation in the object frame, quaternion ``(x, y, z, w)``.
    """

    kind: str
    dimensions: tuple[float, ...]
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = _IDENTITY_QUAT

    def __post_init__(self) -> None:
        if self.kind not in PRIMITIVE_KINDS:
            raise ValueError(
                f"primitive kind {self.kind!r} is not one of {list(PRIMITIVE_KINDS)}"
            )
        expected = _DIM_KEYS[self.kind]
        if len(self.dimensions) != len(expected) or min(self.dimensions) <= 0.0:
            raise ValueError(
                f"{self.kind} dimensions {self.dimensions!r} must be {len(expected)} positive "
                f"numbers {expected} in metres"
            )
        if len(self.position) != 3:
            raise ValueError(f"primitive position {self.position!r} must have 3 numbers")
        if len(self.orientation) != 4 or not math.isclose(
            sum(q * q for q in self.orientation), 1.0, rel_tol=1e-6
        ):
            raise ValueError(
                f"primitive orientation {self.orientation!r} must be a unit quaternion (x, y, z, w)"
            )

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str = "primitive") -> Primitive:
        """Build a primitive from a mapping (a YAML entry).

        Expected keys: ``kind``; the dimension keys of that kind
        (cylinder: ``radius``, ``height``; sphere: ``radius``; box: ``size``
        as 3 numbers); optional ``position`` (3 numbers) and ``orientation``
        (quaternion x, y, z, w) or ``rpy`` (3 angles, radians).
        """
        data = dict(data)
        kind = data.pop("kind", None)
        if kind not in PRIMITIVE_KINDS:
            raise ValueError(f"{where}.kind is {kind!r}; expected one of {list(PRIMITIVE_KINDS)}")
        if kind == "box":
            size = data.pop("size", None)
            if size is None or len(size) != 3:
                raise ValueError(f"{where}.size must be 3 numbers (full lengths, m), got {size!r}")
            dims = tuple(float(v) for v in size)
        else:
            dims = []
            for key in _DIM_KEYS[kind]:
                if key not in data:
                    raise ValueError(f"{where}: a {kind} needs key {key!r} (metres)")
                dims.append(float(data.pop(key)))
            dims = tuple(dims)
        position = tuple(float(v) for v in data.pop("position", (0.0, 0.0, 0.0)))
        if "orientation" in data and "rpy" in data:
            raise ValueError(f"{where}: give either 'orientation' or 'rpy', not both")
        if "rpy" in data:
            orientation = tuple(p.getQuaternionFromEuler([float(v) for v in data.pop("rpy")]))
        else:
            orientation = tuple(float(v) for v in data.pop("orientation", _IDENTITY_QUAT))
        if data:
            raise ValueError(
                f"{where}: unknown keys {sorted(data)}; allowed: kind, "
                f"{', '.join(_DIM_KEYS[kind]) if kind != 'box' else 'size'}, position, "
                "orientation | rpy"
            )
        try:
            return cls(kind, dims, position, orientation)
        except ValueError as err:
            raise ValueError(f"{where}: {err}") from None


@dataclass(frozen=True)
class ObjectSpec:
    """An object as a list of primitives in the object frame (see module doc).

    Attributes
    ----------
    name : str
    primitives : tuple of Primitive
    mass : float
        Mass in kg, used when the object is movable.
    lateral_friction : float
    color : tuple of float, shape (4,)
        RGBA in [0, 1].
    """

    name: str
    primitives: tuple[Primitive, ...]
    mass: float = 0.5
    lateral_friction: float = 0.8
    color: tuple[float, float, float, float] = (0.8, 0.3, 0.2, 1.0)

    def __post_init__(self) -> None:
        if not self.primitives:
            raise ValueError(f"object {self.name!r} has no primitives")
        if self.mass <= 0.0:
            raise ValueError(f"object {self.name!r}: mass must be > 0 kg, got {self.mass}")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ObjectSpec:
        """Build a spec from a mapping, e.g. a YAML object definition.

        Expected keys: ``name`` (str), ``primitives`` (list of primitive
        mappings, see :meth:`Primitive.from_dict`), optional ``mass`` (kg),
        ``lateral_friction``, ``color`` (RGBA).
        """
        data = dict(data)
        allowed = {"name", "primitives", "mass", "lateral_friction", "color"}
        unknown = set(data) - allowed
        if unknown:
            raise ValueError(f"object: unknown keys {sorted(unknown)}; allowed: {sorted(allowed)}")
        name = data.get("name")
        if not isinstance(name, str) or not name:
            raise ValueError(f"object.name must be a non-empty string, got {name!r}")
        prims = data.get("primitives")
        if not isinstance(prims, Sequence) or isinstance(prims, str) or not prims:
            raise ValueError(f"object {name!r}: 'primitives' must be a non-empty list")
        primitives = tuple(
            Primitive.from_dict(entry, where=f"object {name!r}.primitives[{i}]")
            for i, entry in enumerate(prims)
        )
        color = tuple(float(v) for v in data.get("color", (0.8, 0.3, 0.2, 1.0)))
        if len(color) != 4:
            raise ValueError(f"object {name!r}.color must be 4 numbers (RGBA), got {color!r}")
        return cls(
            name=name,
            primitives=primitives,
            mass=float(data.get("mass", 0.5)),
            lateral_friction=float(data.get("lateral_friction", 0.8)),
            color=color,
        )

    def height(self) -> float:
        """Top of the object above the table (m), from its primitives' extents."""
        return max(_primitive_top(prim) for prim in self.primitives)


def _primitive_top(prim: Primitive) -> float:
    """Highest z of a primitive in the object frame (exact for axis-aligned ones)."""
    rot = np.array(p.getMatrixFromQuaternion(prim.orientation)).reshape(3, 3)
    if prim.kind == "sphere":
        extent = prim.dimensions[0]
    elif prim.kind == "box":
        extent = float(np.abs(rot[2]) @ (np.asarray(prim.dimensions) / 2.0))
    else:
        radius, height = prim.dimensions
        axis_z = abs(rot[2, 2])
        extent = axis_z * height / 2.0 + math.sqrt(max(0.0, 1.0 - axis_z**2)) * radius
    return prim.position[2] + extent


def _cylinder() -> ObjectSpec:
    return ObjectSpec(
        name="cylinder",
        primitives=(Primitive("cylinder", (0.04, 0.20), (0.0, 0.0, 0.10)),),
        mass=0.6,
        color=(0.85, 0.35, 0.2, 1.0),
    )


def _cross() -> ObjectSpec:
    """A standing plus sign: vertical post, horizontal bar, spheres at the 5 knots."""
    post_r, bar_r = 0.022, 0.02
    bar_z = 0.13
    return ObjectSpec(
        name="cross",
        primitives=(
            Primitive("cylinder", (post_r, 0.22), (0.0, 0.0, 0.11)),
            Primitive("cylinder", (bar_r, 0.20), (0.0, 0.0, bar_z), _Z_TO_X),
            Primitive("sphere", (0.035,), (0.10, 0.0, bar_z)),
            Primitive("sphere", (0.035,), (-0.10, 0.0, bar_z)),
            Primitive("sphere", (0.04,), (0.0, 0.0, bar_z)),
            Primitive("sphere", (0.035,), (0.0, 0.0, 0.22)),
            Primitive("sphere", (0.035,), (0.0, 0.0, 0.035)),
        ),
        mass=0.5,
        color=(0.2, 0.45, 0.85, 1.0),
    )


def _drill() -> ObjectSpec:
    """A hand drill standing on its battery; the chuck points along +x."""
    return ObjectSpec(
        name="drill",
        primitives=(
            Primitive("box", (0.11, 0.075, 0.045), (0.0, 0.0, 0.0225)),  # battery
            Primitive("cylinder", (0.019, 0.12), (0.0, 0.0, 0.105)),  # handle
            Primitive("cylinder", (0.035, 0.18), (0.03, 0.0, 0.195), _Z_TO_X),  # body
            Primitive("cylinder", (0.016, 0.05), (0.145, 0.0, 0.195), _Z_TO_X),  # chuck
        ),
        mass=1.2,
        color=(0.9, 0.75, 0.1, 1.0),
    )


BUILTIN_OBJECTS = {"cylinder": _cylinder, "cross": _cross, "drill": _drill}


def get_object_spec(name: str) -> ObjectSpec:
    """Return a built-in object by name.

    Raises
    ------
    KeyError
        If ``name`` is not a built-in; the message lists the valid names.
    """
    try:
        return BUILTIN_OBJECTS[name]()
    except KeyError:
        raise KeyError(
            f"unknown object {name!r}; built-in objects are {sorted(BUILTIN_OBJECTS)} "
            "(or define one in YAML and use ObjectSpec.from_dict)"
        ) from None


@dataclass
class _ShapeArrays:
    """Keyword arrays shared by createCollisionShapeArray and createVisualShapeArray."""

    types: list[int] = field(default_factory=list)
    radii: list[float] = field(default_factory=list)
    half_extents: list[list[float]] = field(default_factory=list)
    lengths: list[float] = field(default_factory=list)
    positions: list[list[float]] = field(default_factory=list)
    orientations: list[list[float]] = field(default_factory=list)


def _shape_arrays(spec: ObjectSpec) -> _ShapeArrays:
    arrays = _ShapeArrays()
    for prim in spec.primitives:
        radius, half, length = 0.0, [0.0, 0.0, 0.0], 0.0
        if prim.kind == "cylinder":
            kind = p.GEOM_CYLINDER
            radius, length = prim.dimensions
        elif prim.kind == "sphere":
            kind = p.GEOM_SPHERE
            radius = prim.dimensions[0]
        else:
            kind = p.GEOM_BOX
            half = [d / 2.0 for d in prim.dimensions]
        arrays.types.append(kind)
        arrays.radii.append(radius)
        arrays.half_extents.append(half)
        arrays.lengths.append(length)
        arrays.positions.append(list(prim.position))
        arrays.orientations.append(list(prim.orientation))
    return arrays


def create_collision_shape(client_id: int, spec: ObjectSpec) -> int:
    """Create the object's compound collision shape (in the object frame).

    The returned index can be given to ``createMultiBody`` or used directly
    in ``getClosestPoints(..., collisionShapeB=index,
    collisionShapePositionB=..., collisionShapeOrientationB=...)`` where the
    position/orientation are those of the object frame (see module doc).

    Returns
    -------
    int
        PyBullet collision shape index in ``client_id``.
    """
    a = _shape_arrays(spec)
    shape = p.createCollisionShapeArray(
        shapeTypes=a.types,
        radii=a.radii,
        halfExtents=a.half_extents,
        lengths=a.lengths,
        collisionFramePositions=a.positions,
        collisionFrameOrientations=a.orientations,
        physicsClientId=client_id,
    )
    if shape < 0:
        raise RuntimeError(f"PyBullet could not create the collision shape of {spec.name!r}")
    return shape


def create_visual_shape(client_id: int, spec: ObjectSpec) -> int:
    """Create the object's visual shape (same primitives, the spec's color)."""
    a = _shape_arrays(spec)
    return p.createVisualShapeArray(
        shapeTypes=a.types,
        radii=a.radii,
        halfExtents=a.half_extents,
        lengths=a.lengths,
        rgbaColors=[list(spec.color)] * len(a.types),
        visualFramePositions=a.positions,
        visualFrameOrientations=a.orientations,
        physicsClientId=client_id,
    )


def planar_pose_to_world(
    pose_xy_yaw: Sequence[float], table_height: float
) -> tuple[list[float], list[float]]:
    """Object frame pose in the world from a planar pose.

    Parameters
    ----------
    pose_xy_yaw : array, shape (3,)
        ``(x, y, yaw)`` on the table, metres and radians.
    table_height : float
        World z of the table top.

    Returns
    -------
    position : list of float, shape (3,)
    orientation : list of float, shape (4,)
        Quaternion ``(x, y, z, w)``.
    """
    x, y, yaw = (float(v) for v in pose_xy_yaw)
    half = 0.5 * yaw
    return [x, y, float(table_height)], [0.0, 0.0, math.sin(half), math.cos(half)]


def create_object_body(
    client_id: int,
    spec: ObjectSpec,
    pose_xy_yaw: Sequence[float],
    table_height: float,
    fixed: bool = True,
) -> int:
    """Create the object as a single-link multibody standing on the table.

    The body's base frame is the object frame (module doc), placed at
    ``pose_xy_yaw`` on a table whose top is at ``table_height``. A fixed
    object has mass 0 (static); a movable one has ``spec.mass`` with its
    inertial frame at the object frame (the footprint centre), so that
    ``getBasePositionAndOrientation`` returns the object frame itself; the
    low centre of mass makes movable objects slide rather than tip.

    Returns
    -------
    int
        The body unique id.
    """
    position, orientation = planar_pose_to_world(pose_xy_yaw, table_height)
    collision = create_collision_shape(client_id, spec)
    visual = create_visual_shape(client_id, spec)
    body = p.createMultiBody(
        baseMass=0.0 if fixed else spec.mass,
        baseCollisionShapeIndex=collision,
        baseVisualShapeIndex=visual,
        basePosition=position,
        baseOrientation=orientation,
        physicsClientId=client_id,
    )
    if body < 0:
        raise RuntimeError(f"PyBullet could not create the body of object {spec.name!r}")
    p.changeDynamics(
        body, -1, lateralFriction=spec.lateral_friction, physicsClientId=client_id
    )
    return body
