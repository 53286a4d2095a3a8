"""MCAP run logs: write (:class:`RunLogger`), read and salvage (:func:`read_run`).

Every run writes ``run.mcap`` in its run directory with the Foxglove SDK:
Foxglove's own types as protobuf (:mod:`emds_lab.log.foxglove` builds them
with the SDK's message classes), the project's ``emds_lab.LoopState``,
``emds_lab.Metrics`` and ``emds_lab.FilterTiming`` as JSON with JSON schemas,
plus metadata records (config, seed, version, commit); optionally also live on
the SDK's WebSocket server.
"""

from importlib import import_module
from typing import Any

#: Version of the log format: what a log holds and how (topics, schemas, metadata records).
#: Every run records it in its ``run`` metadata record (``format_version``);
#: ``emds-lab-replay`` reruns and redraws only logs of this version.
FORMAT_VERSION = 1

_EXPORTS = {"LogReadError": "reader", "RunLog": "reader", "read_run": "reader",
            "load_schema": "schemas", "schema_names": "schemas",
            "LiveViewError": "writer", "MCAPLogHandler": "writer", "RunLogger": "writer"}


def __getattr__(name: str) -> Any:
    """Load the reader, writer and schemas on first use (PEP 562), so that importing a
    light submodule (:mod:`emds_lab.log.interrupts`) loads neither mcap nor the SDK."""
    if name in _EXPORTS:
        return getattr(import_module(f"emds_lab.log.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["FORMAT_VERSION", "LiveViewError", "LogReadError", "MCAPLogHandler", "RunLog",
           "RunLogger", "load_schema", "read_run", "schema_names"]
