"""Messages of every kind the project logs, and the JSON schemas to validate them, for the
log tests.

The Foxglove types are validated against Foxglove's official JSON schemas (copies in
``data/foxglove``, MIT, see ``LICENSE`` there); the project's own against its shipped ones.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from emds_lab.log import foxglove as fx
from emds_lab.log import schemas
from emds_lab.log.encoding import to_jsonable
from emds_lab.log.protobuf import ProtobufDecoder

FOXGLOVE_SCHEMAS = Path(__file__).resolve().parent / "data" / "foxglove"


def load_schema(name: str) -> dict:
    """The JSON schema named ``name``: ``foxglove.*`` from ``data/foxglove``, the project's
    (``emds_lab.*``) from :mod:`emds_lab.log.schemas`."""
    if name.startswith("foxglove."):
        path = FOXGLOVE_SCHEMAS / f"{name.removeprefix('foxglove.')}.json"
        schema = json.loads(path.read_text(encoding="utf-8"))
        assert schema["title"] == name, path
        return schema
    return schemas.load_schema(name)


def plain(message: object) -> dict:
    """A message as the reader gives it back: JSON dicts as plain JSON, SDK messages decoded."""
    if isinstance(message, dict):
        return to_jsonable(message)
    schema = type(message).get_schema()
    return ProtobufDecoder().decode(schema.name, schema.data, message.encode())


def loop_state(t: float, i: int = 0) -> dict:
    return {"t": t, "x": np.array([0.1 * i, -0.2, 0.3]), "xdot": np.array([0.0, 2.0, -3.0]),
            "xdot_des": np.array([1e-3, 2.5, -3.0]),
            "s": np.array([0.25]), "h": np.float64(0.75), "attractor": np.zeros(3),
            "extra": {"i": i, "kappa": np.float32(0.5)}}


def scene(t: float):
    line = fx.line_strip(np.array([[0.0, 0.0, 0.0], [0.1, 0.2, 0.3], [0.4, 0.5, 0.6]]),
                         rgba=(1, 0, 0))
    entity = fx.scene_entity(
        t, "world", "all", lines=[line],
        spheres=fx.spheres(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]), 0.02, (0, 1, 0, 0.5)),
        arrows=[fx.arrow([0, 0, 0], [0.0, 0.0, 0.2], rgba=(0, 0, 1))],
        cubes=[fx.cube([0.5, 0, 0], [0.1, 0.2, 0.3])],
        cylinders=[fx.cylinder([0, 0.5, 0], 0.05, 0.2)],
        texts=[fx.text([0, 0, 0.5], "goal")], lifetime=0.5)
    return fx.scene_update([entity])


def every_kind(t: float) -> list[tuple[str, str, object]]:
    """(topic, schema name, message) for each message kind."""
    return [
        ("/loop_state", "emds_lab.LoopState", loop_state(t)),
        ("/metrics", "emds_lab.Metrics", {"success": True, "time_to_grasp": 3.5, "n": 4,
                                          "object": "cross", "not_reached": None}),
        ("/filter", "emds_lab.FilterTiming", {"t": t, "n_particles": 500, "n_evaluated": 120,
                                              "update_s": 0.004, "ess": 250.5,
                                              "resampled": False}),
        ("/tf", "foxglove.FrameTransforms", fx.frame_transforms([
            fx.frame_transform(t, "world", "ee", [0.1, 0.2, 0.3], [0.0, 0.0, 0.0, 1.0]),
            fx.frame_transform(t, "ee", "finger", np.array([0, 0, 0.05]),
                               np.array([0.0, 0.7071067811865476, 0.0, 0.7071067811865476]))])),
        ("/scene", "foxglove.SceneUpdate", scene(t)),
        ("/particles", "foxglove.PointCloud",
         fx.point_cloud(t, "world", np.arange(12.0).reshape(4, 3), np.array([0.1, 0.2, 0.3, 0.4]))),
        ("/log", "foxglove.Log", fx.log_message(t, "INFO", "contact on finger 2", "emds_lab.test")),
    ]
