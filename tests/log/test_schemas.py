"""Shipped schemas: found by name, well formed, and strict enough to catch bad messages."""

from __future__ import annotations

import jsonschema
import pytest

from emds_lab.log import load_schema, schema_names
from emds_lab.log.schemas import SCHEMA_DIR, schema_bytes

from .helpers import every_kind

FOXGLOVE_USED = ["foxglove.FrameTransforms", "foxglove.SceneUpdate", "foxglove.PointCloud",
                 "foxglove.Log"]
EMDS = ["emds_lab.LoopState", "emds_lab.Metrics", "emds_lab.FilterTiming"]


def test_every_needed_schema_is_shipped_under_its_title() -> None:
    names = schema_names()
    for name in FOXGLOVE_USED + EMDS:
        assert name in names
        assert load_schema(name)["title"] == name
    assert (SCHEMA_DIR / "foxglove" / "LICENSE-foxglove").is_file()
    assert "ca8a1ced73b2737d03e2e3f282b57359a1a4cb72" in (SCHEMA_DIR / "foxglove" /
                                                         "SOURCE").read_text()


@pytest.mark.parametrize("name", EMDS)
def test_project_schemas_are_valid_draft_2020_12(name: str) -> None:
    schema = load_schema(name)
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(schema)


def test_unknown_schema_name_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="unknown schema name 'emds_lab.Nope'.*emds_lab.LoopState"):
        schema_bytes("emds_lab.Nope")


def test_messages_of_every_kind_validate() -> None:
    from emds_lab.log.encoding import decode_message, encode_message

    for topic, name, message in every_kind(1.25):
        plain = decode_message(encode_message(message))  # numpy -> plain JSON first
        jsonschema.validate(plain, load_schema(name))


@pytest.mark.parametrize("bad", [
    {"t": 0.0, "x": [0.0], "xdot_des": [0.0], "s": [0.0], "h": 1.5, "attractor": [0.0]},
    {"t": 0.0, "x": [0.0], "xdot_des": [0.0], "s": [0.0], "attractor": [0.0]},
    {"t": 0.0, "x": ["a"], "xdot_des": [0.0], "s": [0.0], "h": 0.5, "attractor": [0.0]},
    {"t": 0.0, "x": [0.0], "xdot_des": [0.0], "s": [0.0], "h": 0.5, "attractor": [0.0],
     "extra": {"k": "text"}},
])
def test_loop_state_schema_rejects_bad_messages(bad: dict) -> None:
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, load_schema("emds_lab.LoopState"))


def test_metrics_schema_is_flat() -> None:
    schema = load_schema("emds_lab.Metrics")
    jsonschema.validate({"a": 1, "b": None, "c": "x", "d": False}, schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"nested": {"a": 1}}, schema)
