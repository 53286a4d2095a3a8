"""MCAP run logs: write (:class:`RunLogger`), read and salvage (:func:`read_run`).

Every run writes ``run.mcap`` in its run directory with the Foxglove SDK:
Foxglove's own types as protobuf (:mod:`emds_lab.log.foxglove` builds them
with the SDK's message classes), the project's ``emds_lab.LoopState``,
``emds_lab.Metrics`` and ``emds_lab.FilterTiming`` as JSON with JSON schemas,
plus metadata records (config, seed, version, commit); optionally also live on
the SDK's WebSocket server. Logs written before the SDK (all JSON, see
:mod:`emds_lab.log.legacy`) are read the same way.
"""

from emds_lab.log.reader import LogReadError, RunLog, read_run
from emds_lab.log.schemas import load_schema, schema_names
from emds_lab.log.writer import LiveViewError, MCAPLogHandler, RunLogger

__all__ = ["LiveViewError", "LogReadError", "MCAPLogHandler", "RunLog", "RunLogger", "load_schema",
           "read_run", "schema_names"]
