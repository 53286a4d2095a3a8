"""The run-log writer before the Foxglove SDK: every message JSON, with mcap's Python writer.

Kept callable so ``emds-lab-bench log`` and ``trial`` can measure it side by
side with :class:`emds_lab.log.RunLogger`, and so tests can write logs in the
old format (which :func:`emds_lab.log.read_run` still reads). Use it with the
JSON builders of :mod:`emds_lab.log.legacy.json_builders`.

Messages are JSON (``message_encoding="json"``) with the shipped JSON
schemas (``schema_encoding="jsonschema"``), so a run opens in Foxglove. Log
and publish times are the run's own clock (``t`` in seconds -> ns), so the
same run gives the same messages.

Crash safety: mcap's Writer keeps the open chunk in memory until it is
closed. :class:`RunLogger` closes it (``Writer.flush``: chunk record +
message indexes + ``file.flush``) once ``flush_interval_s`` of wall time has
passed since the last close: on the next :meth:`RunLogger.write`, and from a
small background thread when the run writes nothing for a while. A process
killed without :meth:`RunLogger.close` therefore loses about the last
``flush_interval_s`` seconds of messages; :func:`emds_lab.log.read_run`
salvages the rest.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from pathlib import Path
from types import TracebackType

from mcap.writer import CompressionType, Writer

from emds_lab import __version__
from emds_lab.log.encoding import encode_message_stdlib as encode_message
from emds_lab.log.legacy.json_builders import log_message
from emds_lab.log.schemas import MESSAGE_ENCODING, SCHEMA_ENCODING, schema_bytes
from emds_lab.log.writer import seconds_to_ns

_log = logging.getLogger(__name__)

LIBRARY = f"emds_lab/{__version__}"
LOG_TOPIC = "/log"


class RunLogger:
    """Context manager that writes one run's ``run.mcap``.

    Parameters
    ----------
    path : str or Path
        File to create (parent folders are created); an existing file is replaced.
    flush_interval_s : float
        Wall-clock seconds after which the open chunk is closed and the file
        flushed, bounding what a killed run loses. 0 closes a chunk per message.
    chunk_size : int
        Uncompressed bytes after which a chunk is closed regardless of time.
    compression : {"zstd", "lz4", "none"}
        Chunk compression.
    background_flush : bool
        Also close chunks from a daemon thread while the run writes nothing.

    Examples
    --------
    >>> with RunLogger("run.mcap") as log:                      # doctest: +SKIP
    ...     log.add_metadata("run", {"seed": "7"})
    ...     log.write("/loop", "emds_lab.LoopState", state, t=0.01)
    """

    def __init__(self, path: str | Path, *, flush_interval_s: float = 1.0,
                 chunk_size: int = 256 * 1024, compression: str = "zstd",
                 background_flush: bool = True) -> None:
        if not flush_interval_s >= 0.0:
            raise ValueError(f"flush_interval_s must be >= 0 seconds, got {flush_interval_s!r}")
        if int(chunk_size) <= 0:
            raise ValueError(f"chunk_size must be a positive number of bytes, got {chunk_size!r}")
        kinds = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                 "none": CompressionType.NONE}
        if compression not in kinds:
            raise ValueError(f"compression must be one of {sorted(kinds)}, got {compression!r}")
        self.path = Path(path)
        self.flush_interval_s = float(flush_interval_s)
        self.chunk_size = int(chunk_size)
        self.compression = compression
        self.n_messages = 0
        self.last_t = 0.0
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self._sequence: dict[int, int] = {}
        self._lock = threading.RLock()
        self._pending = 0  # messages in the open chunk
        self._closed = False
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("wb")
        self._writer = Writer(self._file, chunk_size=self.chunk_size,
                              compression=kinds[compression])
        self._writer.start(profile="", library=LIBRARY)
        self._file.flush()
        self._last_flush = time.monotonic()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if background_flush and self.flush_interval_s > 0.0:
            self._thread = threading.Thread(target=self._flush_loop, daemon=True,
                                            name=f"RunLogger-flush:{self.path.name}")
            self._thread.start()

    # -- writing -------------------------------------------------------------
    def write_many(self, topic: str, schema_name: str, messages) -> None:
        """:meth:`write` for each ``(message, t)`` of one topic, in order."""
        for message, t in messages:
            self.write(topic, schema_name, message, t)

    def write(self, topic: str, schema_name: str, message: dict, t: float) -> None:
        """Append one message.

        Parameters
        ----------
        topic : str
            Channel topic, e.g. ``"/loop_state"``; one schema per topic.
        schema_name : str
            A shipped schema name, e.g. ``"emds_lab.LoopState"``, ``"foxglove.SceneUpdate"``.
        message : dict
            The message; numpy arrays and scalars are converted, NaN and
            +-inf become null.
        t : float
            Run time in seconds (log and publish time).

        Raises
        ------
        ValueError
            Unknown schema name, a topic reused with another schema, a bad
            ``t``, or a closed logger.
        TypeError
            A value JSON cannot represent.
        """
        log_time = seconds_to_ns(t)
        data = encode_message(message)
        with self._lock:
            if self._closed:
                raise ValueError(f"RunLogger for {self.path} is closed; cannot write {topic!r}")
            channel_id = self._channel(topic, schema_name)
            seq = self._sequence[channel_id]
            self._sequence[channel_id] = seq + 1
            self._writer.add_message(channel_id, log_time=log_time, data=data,
                                     publish_time=log_time, sequence=seq)
            self.n_messages += 1
            self._pending += 1
            self.last_t = max(self.last_t, float(t))
            if time.monotonic() - self._last_flush >= self.flush_interval_s:
                self._flush_locked()

    def _channel(self, topic: str, schema_name: str) -> int:
        known = self._channels.get(topic)
        if known is not None:
            if known[1] != schema_name:
                raise ValueError(f"topic {topic!r} was registered with schema {known[1]!r}, "
                                 f"cannot write a {schema_name!r} message on it")
            return known[0]
        schema_id = self._schemas.get(schema_name)
        if schema_id is None:
            schema_id = self._writer.register_schema(schema_name, SCHEMA_ENCODING,
                                                     schema_bytes(schema_name))
            self._schemas[schema_name] = schema_id
        channel_id = self._writer.register_channel(topic, MESSAGE_ENCODING, schema_id)
        self._channels[topic] = (channel_id, schema_name)
        self._sequence[channel_id] = 0
        return channel_id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write a metadata record (e.g. the resolved config, the seed) and flush.

        Parameters
        ----------
        name : str
            Record name, e.g. ``"config"``.
        data : dict of str to str
            Key-value pairs; both keys and values must be strings.
        """
        for key, value in data.items():
            if not isinstance(key, str) or not isinstance(value, str):
                raise TypeError(f"metadata {name!r} must map str to str; entry {key!r} has a "
                                f"{type(value).__name__} value (convert it with str() or json)")
        with self._lock:
            if self._closed:
                raise ValueError(f"RunLogger for {self.path} is closed; cannot add {name!r}")
            self._writer.add_metadata(name, dict(data))
            self._flush_locked()

    # -- flushing and closing --------------------------------------------------
    def flush(self) -> None:
        """Close the open chunk and flush the file now."""
        with self._lock:
            if not self._closed:
                self._flush_locked()

    def _flush_locked(self) -> None:
        self._writer.flush()  # closes the chunk (if it holds messages), flushes the stream
        self._pending = 0
        self._last_flush = time.monotonic()

    def _flush_loop(self) -> None:
        period = max(self.flush_interval_s / 4.0, 0.01)
        while not self._stop.wait(period):
            with self._lock:
                if self._closed:
                    return
                due = time.monotonic() - self._last_flush >= self.flush_interval_s
                if self._pending and due:
                    self._flush_locked()

    def close(self) -> None:
        """Write the summary and footer and close the file (idempotent)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            try:
                self._writer.finish()
            finally:
                self._file.close()
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join()
        _log.debug("wrote %d messages to %s", self.n_messages, self.path)

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._closed

    def __enter__(self) -> RunLogger:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


class MCAPLogHandler(logging.Handler):
    """Forward Python log records to a :class:`RunLogger` as ``foxglove.Log``.

    The log time is the run's clock, not the wall clock, so logs stay
    deterministic: by default the time of the latest message written
    (``logger.last_t``); pass ``clock`` to use another run clock.

    Parameters
    ----------
    run_logger : RunLogger
    topic : str
        Topic of the log lines.
    clock : callable, optional
        Returns the current run time in seconds.
    level : int
        Minimum level handled.
    """

    def __init__(self, run_logger: RunLogger, topic: str = LOG_TOPIC,
                 clock: Callable[[], float] | None = None, level: int = logging.NOTSET) -> None:
        super().__init__(level)
        self.run_logger = run_logger
        self.topic = topic
        self.clock = clock
        self._emitting = threading.local()

    def emit(self, record: logging.LogRecord) -> None:
        if self.run_logger.closed or getattr(self._emitting, "active", False):
            return  # after close, or a record logged while writing one
        self._emitting.active = True
        try:
            t = self.clock() if self.clock is not None else self.run_logger.last_t
            msg = log_message(t, record.levelno, self.format(record), record.name,
                              record.pathname or "", record.lineno or 0)
            self.run_logger.write(self.topic, "foxglove.Log", msg, t)
        except Exception:  # noqa: BLE001 - logging must never raise into the caller
            self.handleError(record)
        finally:
            self._emitting.active = False
