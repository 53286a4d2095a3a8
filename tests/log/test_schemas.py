"""Shipped schemas: found by name, well formed, and strict enough to catch bad messages."""

from __future__ import annotations

import jsonschema
import pytest

from emds_lab.log import RunLogger, read_run, schema_names
from emds_lab.log.schemas import schema_bytes

from .helpers import FOXGLOVE_SCHEMAS, every_kind, load_schema

FOXGLOVE_USED = ["foxglove.FrameTransforms", "foxglove.SceneUpdate", "foxglove.PointCloud",
                 "foxglove.Log"]
EMDS = ["emds_lab.LoopState", "emds_lab.Metrics", "emds_lab.FilterTiming"]


def test_every_project_schema_is_shipped_under_its_title() -> None:
    assert schema_names() == sorted(EMDS)
    for name in FOXGLOVE_USED + EMDS:
        assert load_schema(name)["title"] == name
    assert "MIT" in (FOXGLOVE_SCHEMAS / "LICENSE").read_text()


@pytest.mark.parametrize("name", EMDS)
def test_project_schemas_are_valid_draft_2020_12(name: str) -> None:
    schema = load_schema(name)
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(schema)


def test_unknown_schema_name_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="unknown schema name 'emds_lab.Nope'.*emds_lab.LoopState"):
        schema_bytes("emds_lab.Nope")


def test_messages_of_every_kind_validate(tmp_path) -> None:
    """Written by the SDK writer (protobuf + JSON), read back as dicts that validate against
    the official Foxglove / the project's JSON schemas."""
    kinds = every_kind(1.25)
    with RunLogger(tmp_path / "k.mcap") as log:
        for topic, name, message in kinds:
            log.write(topic, name, message, 1.25)
    run_log = read_run(tmp_path / "k.mcap")
    for topic, name, _ in kinds:
        assert run_log.schema(topic) == name
        expected = "protobuf" if name.startswith("foxglove.") else "json"
        assert run_log.encoding(topic) == expected
        (t, plain), = run_log.messages(topic)
        assert t == 1.25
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
