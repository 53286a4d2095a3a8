"""The Foxglove builders produce messages that validate against the official schemas.

The builders of :mod:`emds_lab.log.foxglove` make the Foxglove SDK's protobuf messages; each
is decoded back the way the reader decodes a log and must be valid against Foxglove's JSON
schema of its type.
"""

from __future__ import annotations

import logging

import jsonschema
import numpy as np
import pytest

from emds_lab.log import foxglove as fx
from emds_lab.log.protobuf import ProtobufDecoder

from .helpers import load_schema, scene


def _plain(message: object) -> dict:
    schema = type(message).get_schema()
    return ProtobufDecoder().decode(schema.name, schema.data, message.encode())


def _validate(message: dict, name: str) -> None:
    jsonschema.validate(message, load_schema(name))


def _rotate(q: dict, v: np.ndarray) -> np.ndarray:
    """Rotate v by the unit quaternion q = {x, y, z, w}."""
    u = np.array([q["x"], q["y"], q["z"]])
    w = q["w"]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


@pytest.mark.parametrize("t, sec, nsec", [(0.0, 0, 0), (1.5, 1, 500_000_000),
                                          (2.000000001, 2, 1), (12.3456789994, 12, 345678999)])
def test_timestamp_splits_seconds(t: float, sec: int, nsec: int) -> None:
    tf = _plain(fx.frame_transform(t, "a", "b", [0, 0, 0], [0, 0, 0, 1]))
    assert tf["timestamp"] == {"sec": sec, "nsec": nsec}


@pytest.mark.parametrize("bad", [-1e-3, float("nan"), float("inf")])
def test_timestamp_rejects_negative_and_non_finite(bad: float) -> None:
    with pytest.raises(ValueError, match="timestamp"):
        fx.timestamp(bad)


def test_frame_transforms_validate() -> None:
    msg = _plain(fx.frame_transforms([fx.frame_transform(
        0.25, "world", "ee", np.array([1.0, 2, 3]), np.array([0, 0, np.sin(0.5), np.cos(0.5)]))]))
    _validate(msg, "foxglove.FrameTransforms")
    tf = msg["transforms"][0]
    assert tf["child_frame_id"] == "ee" and tf["translation"] == {"x": 1.0, "y": 2.0, "z": 3.0}
    assert all(type(v) is float for v in tf["rotation"].values())


def test_scene_update_with_every_primitive_validates() -> None:
    msg = _plain(scene(1.0))
    _validate(msg, "foxglove.SceneUpdate")
    entity = msg["entities"][0]
    _validate(entity, "foxglove.SceneEntity")
    for key, name in [("lines", "LinePrimitive"), ("spheres", "SpherePrimitive"),
                      ("arrows", "ArrowPrimitive"), ("cubes", "CubePrimitive"),
                      ("cylinders", "CylinderPrimitive"), ("texts", "TextPrimitive")]:
        assert entity[key], key
        for prim in entity[key]:
            _validate(prim, f"foxglove.{name}")
    assert entity["lifetime"] == {"sec": 0, "nsec": 500_000_000}
    assert len(entity["lines"][0]["points"]) == 3 and len(entity["spheres"]) == 2


def test_scene_entity_rejects_bad_line_points() -> None:
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        fx.line_strip(np.zeros((4, 2)))


@pytest.mark.parametrize("vector", [[0.0, 0.0, 0.2], [1.0, 0.0, 0.0], [-2.0, 0.0, 0.0],
                                    [0.3, -0.4, 1.2], [0.0, -1.0, 0.0]])
def test_arrow_points_along_vector_with_its_length(vector: list[float]) -> None:
    v = np.asarray(vector)
    a = _plain(fx.arrow([1.0, 2.0, 3.0], v, head_fraction=0.3))
    _validate(a, "foxglove.ArrowPrimitive")
    q = a["pose"]["orientation"]
    assert np.isclose(np.linalg.norm([q["x"], q["y"], q["z"], q["w"]]), 1.0)
    x_axis = _rotate(q, np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(x_axis, v / np.linalg.norm(v), atol=1e-12)
    assert np.isclose(a["shaft_length"] + a["head_length"], np.linalg.norm(v))
    assert np.isclose(a["head_length"], 0.3 * np.linalg.norm(v))


def test_zero_arrow_is_valid_and_empty() -> None:
    a = _plain(fx.arrow([0, 0, 0], [0, 0, 0]))
    _validate(a, "foxglove.ArrowPrimitive")
    assert a["shaft_length"] == 0.0 and a["head_length"] == 0.0


def test_point_cloud_validates_and_unpacks() -> None:
    rng = np.random.default_rng(3)
    pts, vals = rng.normal(size=(50, 3)), rng.uniform(size=50)
    msg = _plain(fx.point_cloud(2.0, "world", pts, vals))
    _validate(msg, "foxglove.PointCloud")
    assert msg["point_stride"] == 16
    assert [f["name"] for f in msg["fields"]] == ["x", "y", "z", "value"]
    back = fx.unpack_point_cloud(msg)
    np.testing.assert_allclose(back[:, :3], pts, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(back[:, 3], vals, rtol=1e-6, atol=1e-7)


def test_point_cloud_rejects_mismatched_values() -> None:
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        fx.point_cloud(0.0, "world", np.zeros((3, 3)), np.zeros(4))


@pytest.mark.parametrize("level, expected", [(logging.DEBUG, 1), (logging.INFO, 2),
                                             (logging.WARNING, 3), (logging.ERROR, 4),
                                             (logging.CRITICAL, 5), ("warn", 3), ("FATAL", 5)])
def test_log_message_levels(level: int | str, expected: int) -> None:
    msg = _plain(fx.log_message(0.5, level, "hello", "emds_lab.x", "file.py", 12))
    _validate(msg, "foxglove.Log")
    assert msg["level"] == expected and msg["line"] == 12


def test_log_message_rejects_unknown_level_name() -> None:
    with pytest.raises(ValueError, match="log level"):
        fx.log_message(0.0, "LOUD", "x", "y")


def test_scene_entity_flattens_lists_of_primitives_and_rejects_junk() -> None:
    a = fx.spheres(np.zeros((2, 3)), 0.1)
    b = fx.spheres(np.ones((1, 3)), 0.2)
    entity = _plain(fx.scene_entity(0.0, "world", "s", spheres=[a, b]))
    _validate(entity, "foxglove.SceneEntity")
    assert [s["size"]["x"] for s in entity["spheres"]] == [0.1, 0.1, 0.2]
    with pytest.raises(TypeError, match="arrows must hold"):
        fx.scene_entity(0.0, "world", "s", arrows=[np.zeros(3)])

