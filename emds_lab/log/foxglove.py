"""Small pure functions that build Foxglove messages with the official Foxglove SDK.

Each builder returns a message object of :mod:`foxglove.messages` (the SDK's
classes for the ``foxglove.*`` schemas); :meth:`emds_lab.log.RunLogger.write`
logs it as protobuf on a typed SDK channel, e.g.::

    logger.write("/tf", "foxglove.FrameTransforms",
                 frame_transforms([frame_transform(t, "world", "ee", p, q)]), t)

Conventions: positions in metres, quaternions as (x, y, z, w), colors as
(r, g, b) or (r, g, b, a) in [0, 1], times in seconds of the run's clock.
"""

from __future__ import annotations

import base64
import logging
import math
from collections.abc import Iterable, Sequence

import numpy as np
from foxglove import messages as fm

ArrayLike = Sequence[float] | np.ndarray

#: Foxglove LineType values.
LINE_STRIP, LINE_LOOP, LINE_LIST = 0, 1, 2
#: Foxglove NumericType value of a 32-bit float.
FLOAT32 = 7
#: Foxglove LogLevel values.
LOG_LEVELS = {"UNKNOWN": 0, "DEBUG": 1, "INFO": 2, "WARNING": 3, "ERROR": 4, "FATAL": 5}

_LINE_TYPES = {LINE_STRIP: fm.LinePrimitiveLineType.LineStrip,
               LINE_LOOP: fm.LinePrimitiveLineType.LineLoop,
               LINE_LIST: fm.LinePrimitiveLineType.LineList}
_LEVELS = [fm.LogLevel.Unknown, fm.LogLevel.Debug, fm.LogLevel.Info, fm.LogLevel.Warning,
           fm.LogLevel.Error, fm.LogLevel.Fatal]
_IDENTITY_Q = (0.0, 0.0, 0.0, 1.0)
_WHITE = (1.0, 1.0, 1.0, 1.0)


def timestamp(t: float) -> fm.Timestamp:
    """Foxglove time (sec, nsec) from seconds.

    Parameters
    ----------
    t : float
        Time in seconds, finite and >= 0.
    """
    t = float(t)
    if not math.isfinite(t) or t < 0.0:
        raise ValueError(f"a timestamp must be a finite time >= 0 s, got {t!r}")
    sec, nsec = divmod(int(round(t * 1e9)), 1_000_000_000)
    return fm.Timestamp(sec, nsec)


def duration(d: float) -> fm.Duration:
    """Foxglove duration (sec, nsec) from seconds (nsec is always >= 0)."""
    d = float(d)
    if not math.isfinite(d):
        raise ValueError(f"a duration must be finite, got {d!r}")
    sec, nsec = divmod(int(round(d * 1e9)), 1_000_000_000)
    return fm.Duration(sec, nsec)


def _xyz(v: ArrayLike, what: str) -> tuple[float, float, float]:
    if len(v) != 3:
        raise ValueError(f"{what} must have 3 components (x, y, z), got {len(v)}")
    return float(v[0]), float(v[1]), float(v[2])


def vector3(v: ArrayLike) -> fm.Vector3:
    """``foxglove.Vector3`` from a 3-vector."""
    x, y, z = _xyz(v, "a vector")
    return fm.Vector3(x=x, y=y, z=z)


def point3(v: ArrayLike) -> fm.Point3:
    """``foxglove.Point3`` from a 3-vector."""
    x, y, z = _xyz(v, "a point")
    return fm.Point3(x=x, y=y, z=z)


def quaternion(q_xyzw: ArrayLike) -> fm.Quaternion:
    """``foxglove.Quaternion`` from (x, y, z, w)."""
    if len(q_xyzw) != 4:
        raise ValueError(f"a quaternion must be (x, y, z, w), got {len(q_xyzw)} components")
    return fm.Quaternion(x=float(q_xyzw[0]), y=float(q_xyzw[1]), z=float(q_xyzw[2]),
                         w=float(q_xyzw[3]))


def color(rgba: ArrayLike) -> fm.Color:
    """``foxglove.Color`` from (r, g, b) or (r, g, b, a) in [0, 1]."""
    if len(rgba) not in (3, 4):
        raise ValueError(f"a color must be (r, g, b) or (r, g, b, a), got {len(rgba)} values")
    a = float(rgba[3]) if len(rgba) == 4 else 1.0
    return fm.Color(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=a)


def pose(position: ArrayLike = (0.0, 0.0, 0.0),
         orientation_xyzw: ArrayLike = _IDENTITY_Q) -> fm.Pose:
    """``foxglove.Pose`` from a position (3,) and a quaternion (x, y, z, w)."""
    return fm.Pose(position=vector3(position), orientation=quaternion(orientation_xyzw))


def frame_transform(t: float, parent: str, child: str, translation: ArrayLike,
                    quaternion_xyzw: ArrayLike) -> fm.FrameTransform:
    """``foxglove.FrameTransform``: pose of frame ``child`` in frame ``parent`` at time t.

    Parameters
    ----------
    t : float
        Time in seconds.
    parent, child : str
        Frame ids.
    translation : array, shape (3,)
        Origin of ``child`` in ``parent``.
    quaternion_xyzw : array, shape (4,)
        Rotation of ``child`` in ``parent``.
    """
    return fm.FrameTransform(timestamp=timestamp(t), parent_frame_id=parent,
                             child_frame_id=child, translation=vector3(translation),
                             rotation=quaternion(quaternion_xyzw))


def frame_transforms(transforms: Iterable[fm.FrameTransform]) -> fm.FrameTransforms:
    """``foxglove.FrameTransforms`` from :func:`frame_transform` messages."""
    return fm.FrameTransforms(transforms=list(transforms))


def line_strip(points: ArrayLike, rgba: ArrayLike = _WHITE, thickness: float = 0.005,
               line_type: int = LINE_STRIP, scale_invariant: bool = False) -> fm.LinePrimitive:
    """``foxglove.LinePrimitive`` through points, e.g. a trajectory.

    Parameters
    ----------
    points : array, shape (n, 3)
        Vertices in the entity's frame.
    rgba : array, shape (3,) or (4,)
        One color for the whole line.
    thickness : float
        Line width in metres (pixels if ``scale_invariant``).
    line_type : int
        ``LINE_STRIP`` (default), ``LINE_LOOP`` or ``LINE_LIST``.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"line points must have shape (n, 3), got {pts.shape}")
    if line_type not in _LINE_TYPES:
        raise ValueError(f"line_type must be 0 (strip), 1 (loop) or 2 (list), got {line_type!r}")
    return fm.LinePrimitive(type=_LINE_TYPES[line_type], pose=pose(), thickness=float(thickness),
                            scale_invariant=bool(scale_invariant),
                            points=[fm.Point3(x=x, y=y, z=z) for x, y, z in pts.tolist()],
                            color=color(rgba))


def spheres(centers: ArrayLike, diameter: float | ArrayLike = 0.01,
            rgba: ArrayLike = _WHITE) -> list[fm.SpherePrimitive]:
    """``foxglove.SpherePrimitive`` list, one sphere per center.

    Parameters
    ----------
    centers : array, shape (n, 3)
    diameter : float or array, shape (n,)
        Sphere diameters in metres.
    rgba : array, shape (3,) or (4,)
    """
    c = np.asarray(centers, dtype=float).reshape(-1, 3)
    d = np.broadcast_to(np.asarray(diameter, dtype=float), (len(c),))
    col = color(rgba)
    return [fm.SpherePrimitive(pose=pose(p), size=fm.Vector3(x=float(di), y=float(di),
                                                            z=float(di)), color=col)
            for p, di in zip(c, d)]


def _quaternion_x_to(direction: Sequence[float]) -> tuple[float, float, float, float]:
    """Shortest rotation (x, y, z, w) taking the +x axis onto a unit vector."""
    vx, vy, vz = direction
    if vx < -1.0 + 1e-9:  # antiparallel: half a turn about z
        return 0.0, 0.0, 1.0, 0.0
    w = 1.0 + vx
    n = math.sqrt(vz * vz + vy * vy + w * w)
    return 0.0, -vz / n, vy / n, w / n


def arrow(start: ArrayLike, vector: ArrayLike, rgba: ArrayLike = _WHITE,
          shaft_diameter: float = 0.004, head_diameter: float = 0.01,
          head_fraction: float = 0.25) -> fm.ArrowPrimitive:
    """``foxglove.ArrowPrimitive`` from a start point and a vector (e.g. a contact force).

    Parameters
    ----------
    start : array, shape (3,)
        Tail of the arrow.
    vector : array, shape (3,)
        Arrow from tail to tip; a zero vector gives a zero-length arrow.
    head_fraction : float
        Share of the length taken by the head, in [0, 1].
    """
    vx, vy, vz = _xyz(vector, "an arrow vector")  # floats: a scene has many arrows
    length = math.sqrt(vx * vx + vy * vy + vz * vz)
    q = _quaternion_x_to((vx / length, vy / length, vz / length)) if length > 0.0 \
        else _IDENTITY_Q
    head = length * float(head_fraction)
    return fm.ArrowPrimitive(pose=pose(start, q), shaft_length=length - head,
                             shaft_diameter=float(shaft_diameter), head_length=head,
                             head_diameter=float(head_diameter), color=color(rgba))


def cube(position: ArrayLike, size: ArrayLike, rgba: ArrayLike = _WHITE,
         orientation_xyzw: ArrayLike = _IDENTITY_Q) -> fm.CubePrimitive:
    """``foxglove.CubePrimitive``: a box at ``position`` with edge lengths ``size`` (3,)."""
    return fm.CubePrimitive(pose=pose(position, orientation_xyzw), size=vector3(size),
                            color=color(rgba))


def cylinder(position: ArrayLike, diameter: float, height: float, rgba: ArrayLike = _WHITE,
             orientation_xyzw: ArrayLike = _IDENTITY_Q) -> fm.CylinderPrimitive:
    """``foxglove.CylinderPrimitive``: axis along the pose's z, center at ``position``."""
    d = float(diameter)
    return fm.CylinderPrimitive(pose=pose(position, orientation_xyzw),
                                size=fm.Vector3(x=d, y=d, z=float(height)), bottom_scale=1.0,
                                top_scale=1.0, color=color(rgba))


def text(position: ArrayLike, content: str, rgba: ArrayLike = _WHITE,
         font_size: float = 12.0) -> fm.TextPrimitive:
    """``foxglove.TextPrimitive``: a billboard label of ``font_size`` pixels."""
    return fm.TextPrimitive(pose=pose(position), billboard=True, font_size=float(font_size),
                            scale_invariant=True, color=color(rgba), text=str(content))


def _primitives(items: Iterable, kind: str, cls: type) -> list:
    """Primitives of one class, with lists of them (as :func:`spheres` returns) flattened."""
    out: list = []
    for item in items:
        if isinstance(item, cls):
            out.append(item)
        elif isinstance(item, (list, tuple)) and all(isinstance(p, cls) for p in item):
            out.extend(item)
        else:
            raise TypeError(f"{kind} must hold foxglove.{cls.__name__} messages (or lists of "
                            f"them), got a {type(item).__name__}")
    return out


def scene_entity(t: float, frame_id: str, id: str, *, lines: Iterable = (),
                 spheres: Iterable = (), arrows: Iterable = (), cubes: Iterable = (),
                 cylinders: Iterable = (), texts: Iterable = (), lifetime: float = 0.0,
                 frame_locked: bool = False) -> fm.SceneEntity:
    """``foxglove.SceneEntity``: primitives sharing a frame, replacing any entity of the same id.

    Parameters
    ----------
    t : float
        Time in seconds.
    frame_id : str
        Frame the primitives are expressed in.
    id : str
        Entity id; a later entity with the same id on the topic replaces it.
    lines, spheres, arrows, cubes, cylinders, texts : iterable
        Primitives from :func:`line_strip`, :func:`spheres`, :func:`arrow`,
        :func:`cube`, :func:`cylinder`, :func:`text`; lists of primitives
        (e.g. two :func:`spheres` results) are flattened.
    lifetime : float
        Seconds after which Foxglove removes the entity; 0 keeps it.
    """
    return fm.SceneEntity(
        timestamp=timestamp(t), frame_id=frame_id, id=id, lifetime=duration(lifetime),
        frame_locked=bool(frame_locked),
        arrows=_primitives(arrows, "arrows", fm.ArrowPrimitive),
        cubes=_primitives(cubes, "cubes", fm.CubePrimitive),
        spheres=_primitives(spheres, "spheres", fm.SpherePrimitive),
        cylinders=_primitives(cylinders, "cylinders", fm.CylinderPrimitive),
        lines=_primitives(lines, "lines", fm.LinePrimitive),
        texts=_primitives(texts, "texts", fm.TextPrimitive))


def scene_update(entities: Iterable[fm.SceneEntity]) -> fm.SceneUpdate:
    """``foxglove.SceneUpdate`` from :func:`scene_entity` messages (no deletions)."""
    return fm.SceneUpdate(entities=list(entities))


def point_cloud(t: float, frame_id: str, points: ArrayLike, values: ArrayLike | None = None,
                value_name: str = "value") -> fm.PointCloud:
    """``foxglove.PointCloud`` of packed float32 fields x, y, z, value.

    Parameters
    ----------
    t : float
        Time in seconds.
    frame_id : str
    points : array, shape (n, 3)
        E.g. particle positions.
    values : array, shape (n,), optional
        A scalar per point (e.g. particle weight) for Foxglove's color map;
        zeros if omitted.
    value_name : str
        Name of the fourth field.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"point cloud points must have shape (n, 3), got {pts.shape}")
    vals = np.zeros(len(pts)) if values is None else np.asarray(values, dtype=float)
    if vals.shape != (len(pts),):
        raise ValueError(f"point cloud values must have shape ({len(pts)},), got {vals.shape}")
    packed = np.empty((len(pts), 4), dtype="<f4")
    packed[:, :3] = pts
    packed[:, 3] = vals
    fields = [fm.PackedElementField(name=name, offset=4 * i,
                                    type=fm.PackedElementFieldNumericType.Float32)
              for i, name in enumerate(("x", "y", "z", value_name))]
    return fm.PointCloud(timestamp=timestamp(t), frame_id=frame_id, pose=pose(), point_stride=16,
                         fields=fields, data=packed.tobytes())


def unpack_point_cloud(message: dict) -> np.ndarray:
    """The packed float32 fields of a point cloud as read back (:meth:`RunLog.messages`).

    Parameters
    ----------
    message : dict
        A decoded ``foxglove.PointCloud`` (``data`` as base64 text, from a
        protobuf or a JSON log).

    Returns
    -------
    data : array, shape (n, n_fields)
        One column per field, in field order (x, y, z, value).
    """
    n_fields = len(message["fields"])
    all_float32 = all(f["type"] == FLOAT32 for f in message["fields"])
    if not all_float32 or message["point_stride"] != 4 * n_fields:
        raise ValueError("only point clouds of packed float32 fields can be unpacked")
    raw = np.frombuffer(base64.b64decode(message["data"]), dtype="<f4")
    return raw.reshape(-1, n_fields).astype(float)


def log_level(level: int | str) -> int:
    """Foxglove LogLevel value from a Python logging level (int) or a level name."""
    if isinstance(level, str):
        name = level.upper()
        name = {"WARN": "WARNING", "CRITICAL": "FATAL"}.get(name, name)
        if name not in LOG_LEVELS:
            raise ValueError(f"unknown log level {level!r}; expected one of {sorted(LOG_LEVELS)}")
        return LOG_LEVELS[name]
    if level >= logging.CRITICAL:
        return LOG_LEVELS["FATAL"]
    if level >= logging.ERROR:
        return LOG_LEVELS["ERROR"]
    if level >= logging.WARNING:
        return LOG_LEVELS["WARNING"]
    if level >= logging.INFO:
        return LOG_LEVELS["INFO"]
    return LOG_LEVELS["DEBUG"] if level > logging.NOTSET else LOG_LEVELS["UNKNOWN"]


def log_message(t: float, level: int | str, message: str, name: str, file: str = "",
                line: int = 0) -> fm.Log:
    """``foxglove.Log``: one log line.

    Parameters
    ----------
    t : float
        Time in seconds.
    level : int or str
        Python logging level (``logging.INFO``) or name (``"INFO"``).
    message, name : str
        Text and logger name.
    file, line : str, int
        Source location, if known.
    """
    return fm.Log(timestamp=timestamp(t), level=_LEVELS[log_level(level)], message=str(message),
                  name=str(name), file=str(file), line=max(int(line), 0))
