"""The project's JSON schemas (``emds/*.json``, JSON Schema draft 2020-12), by schema name.

Runs write the project's topics (e.g. ``"emds_lab.LoopState"``) as JSON with these schemas;
Foxglove's own types go as protobuf with the Foxglove SDK's schemas. A schema's name is
its ``title``.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

SCHEMA_DIR = Path(__file__).resolve().parent
SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"


@lru_cache(maxsize=1)
def _index() -> dict[str, Path]:
    index: dict[str, Path] = {}
    for path in sorted(SCHEMA_DIR.glob("emds/*.json")):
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
        E.g. ``["emds_lab.FilterTiming", "emds_lab.LoopState", "emds_lab.Metrics"]``.
    """
    return sorted(_index())


@lru_cache(maxsize=None)
def schema_bytes(name: str) -> bytes:
    """The schema file's bytes, as registered in an MCAP Schema record.

    Parameters
    ----------
    name : str
        Schema name (its ``title``), e.g. ``"emds_lab.Metrics"``.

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


__all__ = ["MESSAGE_ENCODING", "SCHEMA_DIR", "SCHEMA_ENCODING", "load_schema", "schema_bytes",
           "schema_names"]
