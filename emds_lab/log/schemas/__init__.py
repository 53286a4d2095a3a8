"""The JSON schemas shipped with emds_lab, looked up by schema name.

Two families:

- ``emds/*.json`` (next to this file): the project's own typed schemas (JSON
  Schema draft 2020-12), e.g. ``"emds_lab.LoopState"``; runs write these
  topics as JSON.
- ``emds_lab/log/legacy/schemas/foxglove/*.json``: the official Foxglove JSON
  schemas (MIT, see ``LICENSE-foxglove`` and ``SOURCE`` there), copied
  unchanged. Runs now write Foxglove's types as protobuf with the Foxglove
  SDK's own schemas; these JSON copies are kept for the legacy JSON writer
  (logs written before the SDK) and to check that a decoded message - JSON or
  protobuf - has Foxglove's documented shape.

A schema's name is its ``title``.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

SCHEMA_DIR = Path(__file__).resolve().parent
FOXGLOVE_JSON_DIR = SCHEMA_DIR.parent / "legacy" / "schemas" / "foxglove"
SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"


@lru_cache(maxsize=1)
def _index() -> dict[str, Path]:
    index: dict[str, Path] = {}
    files = [*sorted(SCHEMA_DIR.glob("emds/*.json")), *sorted(FOXGLOVE_JSON_DIR.glob("*.json"))]
    for path in files:
        with path.open("r", encoding="utf-8") as fh:
            title = json.load(fh).get("title")
        if not isinstance(title, str) or not title:
            raise ValueError(f"schema file {path} has no string 'title' (the schema name)")
        if title in index:
            raise ValueError(f"schema name {title!r} is defined twice: {index[title]} and {path}")
        index[title] = path
    return index


def schema_names() -> list[str]:
    """Names of every shipped schema, sorted.

    Returns
    -------
    names : list of str
        E.g. ``["emds_lab.FilterTiming", ..., "foxglove.TextPrimitive"]``.
    """
    return sorted(_index())


@lru_cache(maxsize=None)
def schema_bytes(name: str) -> bytes:
    """The schema file's bytes, as registered in an MCAP Schema record.

    Parameters
    ----------
    name : str
        Schema name (its ``title``), e.g. ``"foxglove.Log"``.

    Raises
    ------
    ValueError
        If no shipped schema has that name.
    """
    index = _index()
    if name not in index:
        raise ValueError(
            f"unknown schema name {name!r}; expected one of: {', '.join(sorted(index))}"
        )
    return index[name].read_bytes()


def load_schema(name: str) -> dict:
    """The schema as a dict (a fresh copy), e.g. to validate with jsonschema.

    Parameters
    ----------
    name : str
        Schema name (its ``title``).
    """
    return json.loads(schema_bytes(name))


__all__ = ["FOXGLOVE_JSON_DIR", "MESSAGE_ENCODING", "SCHEMA_DIR", "SCHEMA_ENCODING", "load_schema",
           "schema_bytes", "schema_names"]
