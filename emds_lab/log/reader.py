"""Read a run's MCAP log back, salvaging what a killed run left behind.

A complete file (with footer and summary) is read with mcap's seeking
reader (``make_reader``). A file without a valid footer - a run killed
before :meth:`RunLogger.close` - is read front to back with ``StreamReader``:
every complete chunk whose CRC checks is kept, reading stops at the first
broken record, and the result says ``salvaged=True``.

Messages are decoded by their channel's encoding: ``json`` (the project's
topics, and every topic of logs written before the Foxglove SDK) with a JSON
parser, ``protobuf`` (the SDK's ``foxglove.*`` types) with message classes
built from the schema record's descriptor set (:mod:`emds_lab.log.protobuf`).
Both give the same plain dicts; nothing in a log executes code.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from emds_lab.log.encoding import decode_message
from emds_lab.log.protobuf import ProtobufDecoder

_log = logging.getLogger(__name__)

RUN_FILE = "run.mcap"
MCAP_MAGIC = b"\x89MCAP0\r\n"


class LogReadError(Exception):
    """A path that is not a readable MCAP run log.

    Attributes
    ----------
    path : Path
        The offending path.
    reason : str
        What was wrong and what was expected.
    """

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


@dataclass
class RunLog:
    """The messages and metadata of one run, as read from ``run.mcap``.

    Attributes
    ----------
    path : Path
        The MCAP file read.
    metadata : dict of str to dict of str to str
        Metadata records by name (the last record wins if a name repeats).
    salvaged : bool
        True if the file was incomplete (no valid footer) and was salvaged.
    salvage_note : str or None
        Where and why salvage stopped reading.
    """

    path: Path
    metadata: dict[str, dict[str, str]]
    salvaged: bool = False
    salvage_note: str | None = None
    _schemas: dict[str, str] = field(default_factory=dict, repr=False)
    _codecs: dict[str, tuple[str, bytes]] = field(default_factory=dict, repr=False)
    _raw: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict, repr=False)
    _decoded: dict[str, list[tuple[float, dict]]] = field(default_factory=dict, repr=False)

    @property
    def n_messages(self) -> int:
        """Number of messages read (recovered, if salvaged)."""
        return sum(len(v) for v in self._raw.values())

    @property
    def start_t(self) -> float:
        """Earliest message time in seconds (0 if there are none)."""
        firsts = [v[0][0] for v in self._raw.values() if v]
        return min(firsts) / 1e9 if firsts else 0.0

    @property
    def end_t(self) -> float:
        """Latest message time in seconds (0 if there are none)."""
        lasts = [v[-1][0] for v in self._raw.values() if v]
        return max(lasts) / 1e9 if lasts else 0.0

    @property
    def duration(self) -> float:
        """Seconds between the first and the last message."""
        return self.end_t - self.start_t

    def topics(self) -> dict[str, dict]:
        """Every channel's schema name, message count and first / last time (s, None if empty).

        Returns
        -------
        topics : dict of str to dict
            ``{topic: {"schema": str, "count": int, "first_t": float, "last_t": float}}``.
        """
        out = {}
        for topic in sorted(self._schemas):
            raw = self._raw.get(topic, [])
            out[topic] = {"schema": self._schemas[topic], "count": len(raw),
                          "first_t": raw[0][0] / 1e9 if raw else None,
                          "last_t": raw[-1][0] / 1e9 if raw else None}
        return out

    def schema(self, topic: str) -> str:
        """Schema name of a topic."""
        self._check_topic(topic)
        return self._schemas[topic]

    def encoding(self, topic: str) -> str:
        """Message encoding of a topic: ``"json"`` or ``"protobuf"``."""
        self._check_topic(topic)
        return self._codecs.get(topic, ("json", b""))[0]

    def messages(self, topic: str) -> list[tuple[float, dict]]:
        """All messages of a topic in time order (file order for equal times).

        Returns
        -------
        messages : list of (float, dict)
            ``(t, message)`` with t in seconds. The list is shared: copy it
            before changing it.

        Raises
        ------
        KeyError
            If the log has no such topic (the message lists the topics it has).
        LogReadError
            If a message cannot be decoded (not a JSON object, not a valid
            protobuf message of the topic's schema, or an unknown encoding).
        """
        self._check_topic(topic)
        if topic not in self._decoded:
            decode = self._decoder(topic)
            decoded = []
            for i, (ns, data) in enumerate(self._raw.get(topic, [])):
                try:
                    decoded.append((ns / 1e9, decode(data)))
                except ValueError as exc:
                    raise LogReadError(self.path, f"message {i} on topic {topic!r} cannot be "
                                                  f"decoded ({exc})") from None
            self._decoded[topic] = decoded
        return self._decoded[topic]

    def _decoder(self, topic: str) -> Callable[[bytes], dict]:
        encoding, schema_data = self._codecs.get(topic, ("json", b""))
        if encoding == "json":
            return decode_message
        if encoding == "protobuf":
            name, protobuf = self._schemas[topic], ProtobufDecoder()
            return lambda data: protobuf.decode(name, schema_data, data)
        raise LogReadError(self.path, f"topic {topic!r} has message encoding {encoding!r}; "
                                      "expected 'json' or 'protobuf'")

    def last_message(self, topic: str) -> tuple[float, dict] | None:
        """The latest message of a topic, or None if the topic is absent or empty."""
        if topic not in self._schemas or not self._raw.get(topic):
            return None
        return self.messages(topic)[-1]

    def _check_topic(self, topic: str) -> None:
        if topic not in self._schemas:
            raise KeyError(f"{self.path} has no topic {topic!r}; it has: "
                           f"{', '.join(sorted(self._schemas)) or 'no topics'}")


class _Collector:
    """Accumulates schemas, channels, messages and metadata while reading."""

    def __init__(self) -> None:
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, tuple[str, str]] = {}
        self.codecs: dict[str, tuple[str, bytes]] = {}
        self.raw: dict[str, list[tuple[int, bytes]]] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.n_skipped = 0

    def add(self, record: object) -> None:
        if isinstance(record, Schema):
            self.schemas[record.id] = record
        elif isinstance(record, Channel):
            schema = self.schemas.get(record.schema_id)
            self.channels[record.id] = (record.topic, schema.name if schema else "")
            self.codecs[record.topic] = (record.message_encoding, schema.data if schema else b"")
            self.raw.setdefault(record.topic, [])
        elif isinstance(record, Message):
            self.add_message(record)
        elif isinstance(record, Metadata):
            self.metadata[record.name] = dict(record.metadata)

    def add_message(self, message: Message) -> None:
        channel = self.channels.get(message.channel_id)
        if channel is None:
            self.n_skipped += 1
            return
        self.raw[channel[0]].append((message.log_time, message.data))

    def to_run_log(self, path: Path, salvaged: bool, note: str | None) -> RunLog:
        raw = {topic: sorted(msgs, key=lambda m: m[0]) for topic, msgs in self.raw.items()}
        schemas = {topic: name for topic, name in self.channels.values()}
        return RunLog(path=path, metadata=self.metadata, salvaged=salvaged, salvage_note=note,
                      _schemas=schemas, _codecs=dict(self.codecs), _raw=raw)


def _resolve(path: str | Path) -> Path:
    p = Path(path)
    if p.is_dir():
        p = p / RUN_FILE
        if not p.is_file():
            raise LogReadError(p.parent, f"directory has no {RUN_FILE}; expected a run "
                                         "directory holding run.mcap, or an .mcap file")
    if not p.exists():
        raise LogReadError(p, "no such file; expected a run directory or an .mcap file")
    if not p.is_file():
        raise LogReadError(p, "not a regular file; expected a run directory or an .mcap file")
    return p


def _check_magic(path: Path, size: int) -> None:
    if size == 0:
        raise LogReadError(path, "file is empty; expected an MCAP file")
    with path.open("rb") as fh:
        head = fh.read(len(MCAP_MAGIC))
    if head == MCAP_MAGIC:
        return
    if len(head) < len(MCAP_MAGIC) and MCAP_MAGIC.startswith(head):
        raise LogReadError(path, f"file is only {size} bytes, cut inside the MCAP magic; "
                                 "expected an MCAP file with at least a header")
    raise LogReadError(path, "not an MCAP file (it does not start with the MCAP magic "
                             "bytes \\x89MCAP0\\r\\n)")


def _read_complete(path: Path) -> RunLog | None:
    """Read an intact file with the seeking reader; None if it has no valid footer/summary."""
    col = _Collector()
    try:
        with path.open("rb") as fh:
            reader = make_reader(fh, validate_crcs=True)
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                return None
            for sid, schema in summary.schemas.items():
                col.schemas[sid] = schema
            for channel in summary.channels.values():
                col.add(channel)
            for _, _, message in reader.iter_messages(log_time_order=False):
                col.add_message(message)
            for metadata in reader.iter_metadata():
                col.add(metadata)
    except Exception as exc:  # noqa: BLE001 - any failure means: salvage instead
        _log.debug("%s is not an intact MCAP file (%s); salvaging", path, exc)
        return None
    n_read = sum(len(v) for v in col.raw.values())
    if n_read != summary.statistics.message_count or col.n_skipped:
        _log.debug("%s: summary counts %d messages, read %d; salvaging", path,
                   summary.statistics.message_count, n_read)
        return None
    return col.to_run_log(path, salvaged=False, note=None)


def _salvage(path: Path, size: int) -> RunLog:
    """Read records front to back, keeping every complete chunk until the first broken one."""
    col = _Collector()
    note = "reached the end of the file without a footer"
    with path.open("rb") as fh:
        records = StreamReader(fh, emit_chunks=True, record_size_limit=size).records
        offset, record = 0, None
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except Exception as exc:  # noqa: BLE001 - a broken or cut record ends salvage
                if isinstance(record, Footer):
                    note = f"all records read, but the closing magic is cut or broken ({exc})"
                    break
                note = (f"last complete record ends at byte {offset}; the next one is cut or "
                        f"broken ({type(exc).__name__}: {exc})")
                break
            offset = fh.tell()
            if isinstance(record, Chunk):
                try:
                    inner = breakup_chunk(record, validate_crc=True)
                except Exception as exc:  # noqa: BLE001
                    note = (f"chunk ending at byte {offset} is broken "
                            f"({type(exc).__name__}: {exc})")
                    break
                for item in inner:
                    col.add(item)
            else:
                col.add(record)
    run_log = col.to_run_log(path, salvaged=True, note=note)
    _log.warning("%s was incomplete: salvaged %d messages (%s)", path, run_log.n_messages, note)
    return run_log


def read_run(path: str | Path) -> RunLog:
    """Read a run log.

    Parameters
    ----------
    path : str or Path
        A run directory holding ``run.mcap``, or an ``.mcap`` file.

    Returns
    -------
    run_log : RunLog
        ``run_log.salvaged`` is True if the file was incomplete; it then
        holds every message of the complete chunks before the first broken
        record.

    Raises
    ------
    LogReadError
        If the path is missing, empty, or not MCAP (the message names the
        path and what was expected).
    """
    file = _resolve(path)
    try:
        size = os.path.getsize(file)
        _check_magic(file, size)
    except OSError as exc:
        raise LogReadError(file, f"cannot be read ({exc.strerror or exc})") from None
    run_log = _read_complete(file)
    return run_log if run_log is not None else _salvage(file, size)
