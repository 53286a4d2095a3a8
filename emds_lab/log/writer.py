"""Write a run's messages to one MCAP file with the Foxglove SDK, optionally live too.

One SDK :class:`foxglove.Context` per run binds the run's channels to its
sinks: the MCAP file (``foxglove.open_mcap``) and, with ``live_port``, the
SDK's WebSocket server (``foxglove.start_server``), which Foxglove connects
to while the run goes on. Foxglove's own types (``foxglove.SceneUpdate``, ...)
go on the SDK's typed channels as protobuf; the project's topics
(``emds_lab.LoopState``, ``emds_lab.Metrics``, ``emds_lab.FilterTiming``)
go on JSON channels with the project's JSON schemas, encoded with orjson.
Log and publish times are the run's own clock (``t`` in seconds -> ns), so the
same run gives the same messages. Metadata records (config, seed, version,
commit) are written with the SDK writer's ``write_metadata``.

Crash safety: the SDK's writer keeps the open chunk in memory until it is
full or flushed. :class:`RunLogger` flushes it (``MCAPWriter.flush``: chunk
record + message indexes + file flush) once ``flush_interval_s`` of wall time
has passed since the last flush: on the next :meth:`RunLogger.write`, and
from a small background thread when the run writes nothing for a while. A
process killed without :meth:`RunLogger.close` therefore loses about the last
``flush_interval_s`` seconds of messages; :func:`emds_lab.log.read_run`
salvages the rest.

Interrupts: a Ctrl-C or SIGTERM that arrives while the main thread is inside a
:class:`RunLogger` call (e.g. between closing the channels and writing the summary)
would leave the file half-closed. The handlers of :mod:`emds_lab.sweep.interrupt` ask
:func:`hold_interrupt` first; a held interrupt is raised as ``KeyboardInterrupt`` as soon
as the call is complete.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import foxglove
from foxglove import channels as fox_channels
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from emds_lab.log.encoding import encode_message
from emds_lab.log.foxglove import log_message
from emds_lab.log.interrupts import _Section, hold_interrupt  # noqa: F401  (re-exported)
from emds_lab.log.schemas import MESSAGE_ENCODING, SCHEMA_ENCODING, schema_bytes

_log = logging.getLogger(__name__)

LOG_TOPIC = "/log"
LIVE_HOST = "127.0.0.1"
_COMPRESSION = {"zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4, "none": None}


class LiveViewError(RuntimeError):
    """The live view's WebSocket server could not start (e.g. its port is taken)."""


def seconds_to_ns(t: float) -> int:
    """Run time in seconds -> integer nanoseconds (MCAP log time).

    Raises
    ------
    ValueError
        If ``t`` is negative or not finite.
    """
    t = float(t)
    if not math.isfinite(t) or t < 0.0:
        raise ValueError(f"message time t must be a finite number of seconds >= 0, got {t!r}")
    return int(round(t * 1e9))


def _typed_channel_class(schema_name: str) -> type:
    """The SDK's channel class of a ``foxglove.*`` schema, e.g. SceneUpdateChannel."""
    cls = getattr(fox_channels, schema_name.removeprefix("foxglove.") + "Channel", None)
    if cls is None:
        known = sorted(n.removesuffix("Channel") for n in dir(fox_channels)
                       if n.endswith("Channel") and n[0].isupper())
        raise ValueError(f"unknown Foxglove schema {schema_name!r}; the Foxglove SDK has "
                         f"channels for: {', '.join('foxglove.' + k for k in known)}")
    return cls


class _Subscriptions:
    """Server listener (Foxglove SDK protocol) that notes when a live client subscribes."""

    def __init__(self) -> None:
        self.subscribed = threading.Event()

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.subscribed.set()

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        """A client left a channel (or the server is closing): nothing to note."""


class RunLogger:
    """Context manager that writes one run's ``run.mcap`` (and serves it live if asked).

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
    compression_level : int
        The compressor's level; 0 is its own default (zstd: 3). The default, 1, is zstd's
        fastest, for a few per cent more bytes than level 3.
    background_flush : bool
        Also close chunks from a daemon thread while the run writes nothing.
    live_port : int, optional
        Also serve every message on the SDK's WebSocket server at
        ``live_host:live_port`` (0: a free port, see :attr:`live_port`).
    live_host : str
        Interface the live server binds to (loopback by default).

    Examples
    --------
    >>> with RunLogger("run.mcap") as log:                      # doctest: +SKIP
    ...     log.add_metadata("run", {"seed": "7"})
    ...     log.write("/loop", "emds_lab.LoopState", state, t=0.01)
    """

    def __init__(self, path: str | Path, *, flush_interval_s: float = 1.0,
                 chunk_size: int = 64 * 1024, compression: str = "zstd",
                 compression_level: int = 1, background_flush: bool = True,
                 live_port: int | None = None, live_host: str = LIVE_HOST) -> None:
        if not flush_interval_s >= 0.0:
            raise ValueError(f"flush_interval_s must be >= 0 seconds, got {flush_interval_s!r}")
        if int(chunk_size) <= 0:
            raise ValueError(f"chunk_size must be a positive number of bytes, got {chunk_size!r}")
        if compression not in _COMPRESSION:
            raise ValueError(f"compression must be one of {sorted(_COMPRESSION)}, "
                             f"got {compression!r}")
        if isinstance(compression_level, bool) or not isinstance(compression_level, int) \
                or not 0 <= compression_level <= 22:
            raise ValueError(f"compression_level must be an integer in 0..22 (0: the "
                             f"compressor's default), got {compression_level!r}")
        if live_port is not None and not 0 <= int(live_port) <= 65535:
            raise ValueError(f"live_port must be a TCP port in 0..65535, got {live_port!r}")
        self.path = Path(path)
        self.flush_interval_s = float(flush_interval_s)
        self.chunk_size = int(chunk_size)
        self.compression = compression
        self.n_messages = 0
        self.last_t = 0.0
        self._channels: dict[str, tuple[Any, str]] = {}  # topic -> channel, schema
        self._lock = threading.RLock()
        self._pending = 0  # messages in the open chunk
        self._closed = False
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._context = foxglove.Context()
        options = MCAPWriteOptions(compression=_COMPRESSION[compression], profile="",
                                   chunk_size=self.chunk_size, compression_threads=0,
                                   compression_level=compression_level)
        self._writer = foxglove.open_mcap(self.path, allow_overwrite=True,
                                          context=self._context, writer_options=options)
        self._writer.flush()
        self._server = None
        self._subscriptions = _Subscriptions()
        self.live_port: int | None = None
        if live_port is not None:
            try:
                self._server = foxglove.start_server(name=f"emds_lab: {self.path.parent.name}",
                                                     host=live_host, port=int(live_port),
                                                     context=self._context,
                                                     server_listener=self._subscriptions)
            except RuntimeError as exc:
                self._writer.close()
                raise LiveViewError(f"cannot serve the live view on {live_host}:{live_port} "
                                    f"({exc})") from None
            self.live_port = self._server.port
            _log.info("live view: open Foxglove and connect to ws://%s:%d", live_host,
                      self.live_port)
        self._last_flush = time.monotonic()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if background_flush and self.flush_interval_s > 0.0:
            self._thread = threading.Thread(target=self._flush_loop, daemon=True,
                                            name=f"RunLogger-flush:{self.path.name}")
            self._thread.start()

    def wait_for_live_client(self, timeout_s: float) -> bool:
        """Wait until a live client (Foxglove) subscribes to a channel, at most ``timeout_s``.

        Returns
        -------
        subscribed : bool
            True if a client subscribed in time; False if not, or without a live server.
        """
        if self._server is None:
            return False
        if not self._subscriptions.subscribed.is_set():
            _log.info("waiting up to %.0f s for Foxglove to connect to ws://127.0.0.1:%d",
                      timeout_s, self.live_port)
        return self._subscriptions.subscribed.wait(max(float(timeout_s), 0.0))

    # -- writing -------------------------------------------------------------
    def write(self, topic: str, schema_name: str, message: Any, t: float) -> None:
        """Append one message.

        Parameters
        ----------
        topic : str
            Channel topic, e.g. ``"/loop_state"``; one schema per topic.
        schema_name : str
            ``"foxglove.<Type>"`` (a message of :mod:`foxglove.messages`, e.g.
            from :mod:`emds_lab.log.foxglove`) or a project schema such as
            ``"emds_lab.LoopState"`` (a dict; numpy arrays and scalars are
            converted, NaN and +-inf become null).
        message : foxglove message or dict
        t : float
            Run time in seconds (log and publish time).

        Raises
        ------
        ValueError
            Unknown schema name, a topic reused with another schema, a bad
            ``t``, or a closed logger.
        TypeError
            A value JSON cannot represent, or a message of the wrong type.
        """
        if not schema_name.startswith("foxglove."):  # a project schema: a dict as JSON
            self.write_many(topic, schema_name, ((message, t),))
            return
        log_time = seconds_to_ns(t)
        with self._lock, _Section():
            self._check_open(topic)
            channel = self._channel(topic, schema_name)
            try:
                channel.log(message, log_time=log_time)
            except TypeError:
                raise TypeError(f"topic {topic!r} takes {schema_name} messages (see "
                                f"emds_lab.log.foxglove), got a "
                                f"{type(message).__name__}") from None
            self._wrote_locked(1, float(t))

    def write_many(self, topic: str, schema_name: str,
                   messages: Sequence[tuple[Any, float]]) -> None:
        """Append several messages of one topic, in order: the same as :meth:`write` for
        each ``(message, t)``; project-schema (dict) messages take the lock, the interrupt
        guard and the channel once (the loop writes its state in groups,
        :class:`emds_lab.tasks.runner.LoopLogger`).

        Raises
        ------
        ValueError, TypeError
            As :meth:`write`; the messages before the bad one are written.
        """
        if schema_name.startswith("foxglove."):
            for message, t in messages:
                self.write(topic, schema_name, message, t)
            return
        with self._lock, _Section():
            self._check_open(topic)
            log = self._channel(topic, schema_name).base.log  # skips the SDK's type checks
            written, last = 0, self.last_t
            try:
                for message, t in messages:
                    log(encode_message(message), seconds_to_ns(t))
                    written += 1
                    if t > last:
                        last = float(t)
            finally:
                self._wrote_locked(written, last)

    def _check_open(self, topic: str) -> None:
        if self._closed:
            raise ValueError(f"RunLogger for {self.path} is closed; cannot write {topic!r}")

    def _wrote_locked(self, n: int, t: float) -> None:
        """Count ``n`` messages written, the latest at ``t``; flush when one is due."""
        self.n_messages += n
        self._pending += n
        if t > self.last_t:
            self.last_t = t
        if time.monotonic() - self._last_flush >= self.flush_interval_s:
            self._flush_locked()

    def _channel(self, topic: str, schema_name: str) -> Any:
        """The topic's channel, registered at its first message (one schema per topic)."""
        known = self._channels.get(topic)
        if known is not None:
            if known[1] != schema_name:
                raise ValueError(f"topic {topic!r} was registered with schema {known[1]!r}, "
                                 f"cannot write a {schema_name!r} message on it")
            return known[0]
        if schema_name.startswith("foxglove."):
            channel = _typed_channel_class(schema_name)(topic, context=self._context)
        else:
            schema = foxglove.Schema(name=schema_name, encoding=SCHEMA_ENCODING,
                                     data=schema_bytes(schema_name))
            channel = foxglove.Channel(topic, schema=schema, message_encoding=MESSAGE_ENCODING,
                                       context=self._context)
        self._channels[topic] = (channel, schema_name)
        return channel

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
        with self._lock, _Section():
            if self._closed:
                raise ValueError(f"RunLogger for {self.path} is closed; cannot add {name!r}")
            self._writer.write_metadata(name, dict(data))
            self._flush_locked()

    # -- flushing and closing --------------------------------------------------
    def flush(self) -> None:
        """Close the open chunk and flush the file now."""
        with self._lock:
            if not self._closed:
                self._flush_locked()

    def _flush_locked(self) -> None:
        self._writer.flush()  # finishes the chunk (if any) and flushes the file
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
        """Stop the live server, write the summary and footer, close the file (idempotent)."""
        with self._lock, _Section():
            if self._closed:
                return
            self._closed = True
            try:
                if self._server is not None:
                    self._server.stop()
                for channel, _ in self._channels.values():
                    channel.close()
            finally:
                self._writer.close()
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
