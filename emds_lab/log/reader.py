"""Read a run's MCAP log back, salvaging what a killed run or damage left behind.

Every file is read front to back by :func:`emds_lab.log.scan.scan`: every chunk whose CRC
checks is kept, before and after damage (reading resyncs on the next valid record), and
the data section and summary CRCs are checked. The schema and channel records of the
summary (when its CRC checks) name the channels of chunks whose own definitions were
lost; the message and metadata indexes are compared with what was read. What was lost
or does not check is in :attr:`RunLog.problems`; ``salvaged`` is True unless the file is
complete and intact.

Messages are decoded by their channel's encoding: ``json`` (the project's
topics, and every topic of logs written before the Foxglove SDK) with a JSON
parser, ``protobuf`` (the SDK's ``foxglove.*`` types) with message classes
built from the schema record's descriptor set (:mod:`emds_lab.log.protobuf`).
Both give the same plain dicts; nothing in a log executes code.

Every read keeps within the budgets of :mod:`emds_lab.budgets` (file size, decompressed
bytes, records, messages, schemas, JSON depth), enforced while reading: what exceeds one is
a ``budget`` problem (:attr:`RunLog.over_budget`) and what was read before it is kept.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from mcap.records import (
    Channel,
    Chunk,
    DataEnd,
    Message,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
)

from emds_lab import budgets
from emds_lab.budgets import BudgetError, check_json_bytes, mib
from emds_lab.log.encoding import decode_message
from emds_lab.log.protobuf import ProtobufDecoder
from emds_lab.log.scan import MCAP_MAGIC, Problem, Scan, scan, summary_records

_log = logging.getLogger(__name__)

RUN_FILE = "run.mcap"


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
    metadata_names : list of str
        The name of every metadata record read, in file order (a repeated name is listed
        each time).
    salvaged : bool
        True if the file was incomplete (no valid footer) or damaged.
    salvage_note : str or None
        One line: what was lost and how many messages were recovered.
    problems : list of dict
        ``{"kind", "start", "end", "what"}``: ``kind`` is ``lost`` (bytes that were not
        read, e.g. a cut or a record that does not parse), ``crc`` (a CRC mismatch; the
        bytes it covers), ``inconsistent`` (an index that disagrees with the data) or
        ``unverified`` (a CRC the writer did not record) or ``budget`` (a record over a
        budget of :mod:`emds_lab.budgets`, or where reading stopped because a total was
        spent); ``start`` / ``end`` are byte offsets or None.
    expected_messages : int or None
        The message count of the file's summary, when the summary checks.
    """

    path: Path
    metadata: dict[str, dict[str, str]]
    metadata_names: list[str] = field(default_factory=list)
    salvaged: bool = False
    salvage_note: str | None = None
    problems: list[dict] = field(default_factory=list)
    expected_messages: int | None = None
    _schemas: dict[str, str] = field(default_factory=dict, repr=False)
    _codecs: dict[str, tuple[str, bytes]] = field(default_factory=dict, repr=False)
    _raw: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict, repr=False)
    _decoded: dict[str, list[tuple[float, dict]]] = field(default_factory=dict, repr=False)

    @property
    def n_messages(self) -> int:
        """Number of messages read (recovered, if salvaged)."""
        return sum(len(v) for v in self._raw.values())

    @property
    def damaged(self) -> bool:
        """True if bytes were lost, a CRC did not match or an index disagrees with the data."""
        return any(p["kind"] != "unverified" for p in self.problems)

    @property
    def over_budget(self) -> str | None:
        """The first budget exceeded while reading or decoding (one line), or None."""
        return next((p["what"] for p in self.problems if p["kind"] == "budget"), None)

    @property
    def lost_messages(self) -> int | None:
        """Messages the summary counts that were not recovered (None without a summary)."""
        if self.expected_messages is None:
            return None
        return max(0, self.expected_messages - self.n_messages)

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
            raw = self._raw.get(topic, [])
            self._decoded[topic] = [self._decode(decode, topic, i, ns, data)
                                    for i, (ns, data) in enumerate(raw)]
        return self._decoded[topic]

    def _decode(self, decode: Callable[[bytes], dict], topic: str, i: int, ns: int,
                data: bytes) -> tuple[float, dict]:
        try:
            return ns / 1e9, decode(data)
        except BudgetError as exc:  # noted, so that the file is known to be over a budget
            what = f"message {i} on topic {topic!r}: {exc}"
            if all(p["what"] != what for p in self.problems):
                self.problems.append(Problem("budget", None, None, what).as_dict())
            raise LogReadError(self.path, what) from None
        except (ValueError, RecursionError) as exc:
            raise LogReadError(self.path, f"message {i} on topic {topic!r} cannot be "
                                          f"decoded ({exc})") from None

    def _decoder(self, topic: str) -> Callable[[bytes], dict]:
        encoding, schema_data = self._codecs.get(topic, ("json", b""))
        if encoding == "json":
            def decode_json(data: bytes) -> dict:
                check_json_bytes(data, "the message")
                return decode_message(data)

            return decode_json
        if encoding == "protobuf":
            name, protobuf = self._schemas[topic], ProtobufDecoder()
            return lambda data: protobuf.decode(name, schema_data, data)
        raise LogReadError(self.path, f"topic {topic!r} has message encoding {encoding!r}; "
                                      "expected 'json' or 'protobuf'")

    def last_message(self, topic: str) -> tuple[float, dict] | None:
        """The latest message of a topic, or None if the topic is absent or empty (only that
        message is decoded).

        Raises
        ------
        LogReadError
            If the message cannot be decoded.
        """
        raw = self._raw.get(topic) if topic in self._schemas else None
        if not raw:
            return None
        if topic in self._decoded:
            return self._decoded[topic][-1]
        return self._decode(self._decoder(topic), topic, len(raw) - 1, *raw[-1])

    def _check_topic(self, topic: str) -> None:
        if topic not in self._schemas:
            raise KeyError(f"{self.path} has no topic {topic!r}; it has: "
                           f"{', '.join(sorted(self._schemas)) or 'no topics'}")


class _Collector:
    """Builds a RunLog from a :class:`~emds_lab.log.scan.Scan`, cross-checking the indexes."""

    def __init__(self, result: Scan) -> None:
        self.scan = result
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, tuple[str, int]] = {}
        self.encodings: dict[int, str] = {}
        self.messages: list[Message] = []
        self.metadata: dict[str, dict[str, str]] = {}
        self.metadata_at: dict[int, Metadata] = {}
        self.metadata_names: list[str] = []
        self.n_unknown_channel = 0

    def collect(self) -> None:
        scan_result = self.scan
        has_chunks = any(isinstance(r, Chunk) for _, r in scan_result.records)
        by_chunk: dict[int, list[tuple[Message, int]]] = {}
        for offset, record in scan_result.chunk_records:
            if isinstance(record, Message):
                chunk = by_chunk.setdefault(offset, [])
                chunk.append((record, scan_result.message_offsets[offset][len(chunk)]))
                self.messages.append(record)
            else:
                self._add_definition(record)
        lost_starts = [p.start for p in scan_result.problems if p.start is not None]
        last_chunk = None
        for offset, record in scan_result.records:
            if last_chunk is not None and any(last_chunk < s < offset for s in lost_starts):
                last_chunk = None  # this index follows a lost chunk
            if isinstance(record, Chunk):
                last_chunk = offset
            elif isinstance(record, MessageIndex) and last_chunk is not None:
                self._check_message_index(offset, record, by_chunk.get(last_chunk, []))
            elif isinstance(record, Metadata):
                self.metadata[record.name] = dict(record.metadata)
                self.metadata_names.append(record.name)
                self.metadata_at[offset] = record
            elif isinstance(record, Message) and not has_chunks:
                self.messages.append(record)
            elif isinstance(record, (Schema, Channel)):
                self._add_definition(record)
            if isinstance(record, DataEnd):
                last_chunk = None
        for record in summary_records(scan_result):
            if isinstance(record, (Schema, Channel)):
                self._add_definition(record)
            elif isinstance(record, MetadataIndex):
                self._check_metadata_index(record)

    def _add_definition(self, record: Schema | Channel) -> None:
        if isinstance(record, Schema):
            self.schemas.setdefault(record.id, record)
            return
        known = self.channels.get(record.id)
        if known is None:
            self.channels[record.id] = (record.topic, record.schema_id)
            self.encodings[record.id] = record.message_encoding
        elif known != (record.topic, record.schema_id):
            self.scan.problems.append(Problem(
                "inconsistent", None, None, f"channel {record.id} is defined twice: "
                f"{known[0]!r} and {record.topic!r}; the first definition is used"))

    def _check_message_index(self, offset: int, index: MessageIndex,
                             chunk: list[tuple[Message, int]]) -> None:
        logged = [(m.log_time, at) for m, at in chunk if m.channel_id == index.channel_id]
        if [tuple(entry) for entry in index.records] != logged:
            self.scan.problems.append(Problem(
                "inconsistent", offset, None, f"message index of channel {index.channel_id} "
                "disagrees with its chunk (the chunk's messages are used)"))

    def _check_metadata_index(self, index: MetadataIndex) -> None:
        record = self.metadata_at.get(index.offset)
        if record is None or record.name != index.name:
            self.scan.problems.append(Problem(
                "lost", index.offset, index.offset + index.length,
                f"metadata record {index.name!r} listed in the summary was not read"))

    def to_run_log(self, path: Path) -> RunLog:
        raw: dict[str, list[tuple[int, bytes]]] = {}
        schemas: dict[str, str] = {}
        codecs: dict[str, tuple[str, bytes]] = {}
        for channel_id, (topic, schema_id) in self.channels.items():
            raw.setdefault(topic, [])
            schema = self.schemas.get(schema_id)
            schemas[topic] = schema.name if schema is not None else ""
            codecs[topic] = (self.encodings[channel_id],
                             schema.data if schema is not None else b"")
        for message in self.messages:
            channel = self.channels.get(message.channel_id)
            if channel is None:
                self.n_unknown_channel += 1
                continue
            raw[channel[0]].append((message.log_time, message.data))
        if self.n_unknown_channel:
            self.scan.problems.append(Problem(
                "lost", None, None, f"{self.n_unknown_channel} messages name a channel whose "
                "definition was lost"))
        raw = {topic: sorted(msgs, key=lambda m: m[0]) for topic, msgs in raw.items()}
        expected = None
        for record in summary_records(self.scan):
            if isinstance(record, Statistics):
                expected = record.message_count
        problems = [p.as_dict() for p in self.scan.problems]
        damaged = any(p["kind"] != "unverified" for p in problems)
        salvaged = damaged or not self.scan.closed
        n_read = sum(len(v) for v in raw.values())
        if expected is not None and n_read != expected and not damaged:
            problems.append(Problem("inconsistent", None, None, f"the summary counts {expected} "
                                    f"messages, {n_read} were read").as_dict())
            salvaged = True
        note = _salvage_note(self.scan, problems, n_read, expected) if salvaged else None
        return RunLog(path=path, metadata=self.metadata, metadata_names=self.metadata_names,
                      salvaged=salvaged, salvage_note=note,
                      problems=problems, expected_messages=expected,
                      _schemas=schemas, _codecs=codecs, _raw=raw)


def _salvage_note(result: Scan, problems: list[dict], n_read: int, expected: int | None) -> str:
    parts = []
    if not result.closed:
        parts.append("no footer (the run was killed or the file is cut)")
    lost = [p for p in problems if p["kind"] != "unverified"]
    for p in lost[:3]:
        where = f"bytes {p['start']}..{p['end']}: " if p["start"] is not None else ""
        parts.append(f"{where}{p['what']}")
    if len(lost) > 3:
        parts.append(f"{len(lost) - 3} more problems")
    of = f" of {expected}" if expected is not None else ""
    parts.append(f"recovered {n_read}{of} messages")
    return "; ".join(parts)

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


def _read_bytes(path: Path, size: int) -> bytes:
    if size > budgets.LOG_FILE_BYTES:
        raise LogReadError(path, f"file is {size} bytes, over the "
                                 f"{mib(budgets.LOG_FILE_BYTES)} log file budget")
    return path.read_bytes()

def read_run(path: str | Path, warn: bool = True) -> RunLog:
    """Read a run log.

    Parameters
    ----------
    path : str or Path
        A run directory holding ``run.mcap``, or an ``.mcap`` file.
    warn : bool
        Log a warning when the file was incomplete, damaged or over a budget (callers
        that report it themselves pass False).

    Returns
    -------
    run_log : RunLog
        ``run_log.salvaged`` is True if the file was incomplete or damaged; it
        then holds every message of every intact chunk, and ``run_log.problems``
        says what was lost.

    Raises
    ------
    LogReadError
        If the path is missing, empty, not MCAP, or larger than the log file budget (the
        message names the path and what was expected).
    """
    file = _resolve(path)
    try:
        size = os.path.getsize(file)
        _check_magic(file, size)
        data = _read_bytes(file, size)
    except OSError as exc:
        raise LogReadError(file, f"cannot be read ({exc.strerror or exc})") from None
    collector = _Collector(scan(data))
    collector.collect()
    run_log = collector.to_run_log(file)
    if run_log.salvaged and warn:
        _log.warning("%s was incomplete or damaged: %s", file, run_log.salvage_note)
    return run_log
