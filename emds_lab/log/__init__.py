"""MCAP run logs: write (:class:`RunLogger`), read and salvage (:func:`read_run`).

Every run writes ``run.mcap`` in its run directory: JSON messages with JSON
schemas - Foxglove's own types (:mod:`emds_lab.log.foxglove` builds them) and
the project's ``emds_lab.LoopState``, ``emds_lab.Metrics`` and
``emds_lab.FilterTiming`` - plus metadata records (config, seed, version).
"""

from emds_lab.log.reader import LogReadError, RunLog, read_run
from emds_lab.log.schemas import load_schema, schema_names
from emds_lab.log.writer import MCAPLogHandler, RunLogger

__all__ = ["LogReadError", "MCAPLogHandler", "RunLog", "RunLogger", "load_schema", "read_run",
           "schema_names"]
