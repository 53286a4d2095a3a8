"""Walk the records of an MCAP file, damaged or not, and say what was lost.

An MCAP record is an opcode byte, a little-endian uint64 length and that many bytes.
:func:`scan` reads them front to back with mcap's own record classes
(``mcap.records``) over a bounded, strict byte stream. A record that does not parse
(unknown opcode, a length past the end, fields that do not fill the length exactly), or a
chunk whose CRC does not match its data, is *damage*: its bytes are reported as lost and
reading resyncs on the next offset where a valid record starts (a chunk whose CRC
matches, or a record followed by another valid record). So every intact chunk is read,
before and after damage.

CRCs checked: each chunk's uncompressed CRC, each attachment's CRC, the data section CRC
(in ``DataEnd``; emds_lab's writer fills it in) and the summary CRC (in the footer). A
mismatch is reported with the bytes it covers.

Bounded work (:mod:`emds_lab.budgets`): a chunk that declares more uncompressed bytes than
the chunk budget is lost without being decompressed; the others are decompressed through a
stream reader in pieces of at most 1 MiB, to at most their declared size, and every piece
counts against the file's total (chunks that fail their CRC and the chunks tried while
resyncing included), as do the bytes of the candidate records resyncing parses. Records,
messages and resync attempts are counted too. A chunk or a message over its own budget is
reported as a ``budget`` problem and reading goes on; once a total is spent, reading stops
there with a ``budget`` problem covering the rest of the file (what was read before is kept).
"""

from __future__ import annotations

import io
import re
import struct
import zlib
from dataclasses import dataclass, field

from mcap.data_stream import ReadDataStream
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Message,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Opcode,
    Schema,
    Statistics,
    SummaryOffset,
)

from emds_lab import budgets
from emds_lab.budgets import mib

MCAP_MAGIC = b"\x89MCAP0\r\n"
_PIECE = 2**20  # bytes decompressed at a time

_RECORD_TYPES: dict[int, type] = {
    Opcode.HEADER: Header, Opcode.FOOTER: Footer, Opcode.SCHEMA: Schema,
    Opcode.CHANNEL: Channel, Opcode.MESSAGE: Message, Opcode.CHUNK: Chunk,
    Opcode.MESSAGE_INDEX: MessageIndex, Opcode.CHUNK_INDEX: ChunkIndex,
    Opcode.ATTACHMENT: Attachment, Opcode.ATTACHMENT_INDEX: AttachmentIndex,
    Opcode.STATISTICS: Statistics, Opcode.METADATA: Metadata,
    Opcode.METADATA_INDEX: MetadataIndex, Opcode.SUMMARY_OFFSET: SummaryOffset,
    Opcode.DATA_END: DataEnd,
}
# where a record could start: a known opcode and a length below 4 GiB
_CANDIDATE = re.compile(rb"(?=[\x01-\x0f][\x00-\xff]{4}\x00\x00\x00\x00)")
_SUMMARY_KINDS = (Schema, Channel, Statistics, ChunkIndex, AttachmentIndex, MetadataIndex,
                  SummaryOffset)


class BadRecord(Exception):
    """A record that does not parse, or a chunk whose data does not check."""


class OverBudget(BadRecord):
    """A chunk or a message larger than its budget (the record is lost, reading goes on)."""


class Spent(Exception):
    """A total budget of the file is spent: reading stops here."""


@dataclass
class _Work:
    """What reading one file has used so far of its total budgets."""

    decompressed: int = 0
    records: int = 0
    messages: int = 0
    resyncs: int = 0

    def spend(self, n: int) -> None:
        self.decompressed += n
        if self.decompressed > budgets.LOG_TOTAL_BYTES:
            raise Spent(f"more than {mib(budgets.LOG_TOTAL_BYTES)} decompressed or parsed "
                        f"({self.decompressed} bytes), over the total decompressed-bytes budget")

    def record(self) -> None:
        self.records += 1
        if self.records > budgets.LOG_RECORDS:
            raise Spent(f"more than {budgets.LOG_RECORDS} records, over the record budget")

    def add_messages(self, n: int) -> None:
        self.messages += n
        if self.messages > budgets.LOG_MESSAGES:
            raise Spent(f"more than {budgets.LOG_MESSAGES} messages, over the message budget")

    def resync(self) -> None:
        self.resyncs += 1
        if self.resyncs > budgets.LOG_RESYNC_TRIES:
            raise Spent(f"more than {budgets.LOG_RESYNC_TRIES} places tried while resyncing "
                        "after damage, over the resync budget")


class _StrictStream(ReadDataStream):
    """mcap's ReadDataStream, but a short read is an error (not silently fewer bytes)."""

    def read(self, length: int) -> bytes:
        data = super().read(length) if length else b""
        if len(data) != length:
            raise BadRecord(f"a field wants {length} bytes, only {len(data)} are left")
        return data


@dataclass
class Problem:
    """One thing wrong with the file: lost bytes, a CRC mismatch or an inconsistency."""

    kind: str  # "lost" | "crc" | "inconsistent" | "unverified" | "budget"
    start: int | None
    end: int | None
    what: str

    def as_dict(self) -> dict:
        return {"kind": self.kind, "start": self.start, "end": self.end, "what": self.what}


@dataclass
class Scan:
    """What :func:`scan` found, in file order."""

    size: int
    records: list[tuple[int, McapRecord]] = field(default_factory=list)  # top level, parsed
    chunk_records: list[tuple[int, McapRecord]] = field(default_factory=list)  # (chunk offset, r)
    #: chunk offset -> offset of each of its messages in its uncompressed data
    message_offsets: dict[int, list[int]] = field(default_factory=dict)
    problems: list[Problem] = field(default_factory=list)
    footer: Footer | None = None
    closed: bool = False  # footer and closing magic present
    summary_verified: bool = False
    data_verified: bool = False  # the data section CRC was recorded and matches
    data_end: tuple[int, DataEnd] | None = None  # the DataEnd record and its offset
    reached: int = 0  # offset of the record being read (where reading stopped, if it did)

    def lose(self, start: int, end: int, what: str, kind: str = "lost") -> None:
        self.problems.append(Problem(kind, start, end, what))


def _parse_at(buf: bytes, pos: int, work: _Work | None = None) -> tuple[McapRecord, int]:
    """The record starting at ``pos`` and the offset after it (BadRecord if none); with
    ``work``, its bytes count against the file's total."""
    if pos + 9 > len(buf):
        raise BadRecord(f"cut: {len(buf) - pos} bytes left, a record header needs 9")
    opcode = buf[pos]
    (length,) = struct.unpack_from("<Q", buf, pos + 1)
    kind = _RECORD_TYPES.get(opcode)
    if kind is None:
        raise BadRecord(f"unknown record opcode 0x{opcode:02x}")
    end = pos + 9 + length
    if end > len(buf):
        raise BadRecord(f"{kind.__name__} record of {length} bytes runs past the end "
                        f"of the file ({len(buf) - pos - 9} bytes left)")
    if work is not None:
        work.spend(length)
    return _parse_body(kind, buf[pos + 9:end], length), end


def _message_index(body: bytes) -> MessageIndex:
    """A MessageIndex body (u16 channel, u32 byte length, (u64, u64) pairs), parsed in C."""
    if len(body) < 6:
        raise BadRecord("MessageIndex record: shorter than its fixed fields")
    channel_id, n_bytes = struct.unpack_from("<HI", body, 0)
    if n_bytes % 16 or 6 + n_bytes != len(body):
        raise BadRecord(f"MessageIndex record: {n_bytes} bytes of entries do not fill "
                        f"its {len(body)} bytes")
    return MessageIndex(channel_id=channel_id,
                        records=list(struct.iter_unpack("<QQ", body[6:])))


def _parse_body(kind: type, body: bytes, length: int) -> McapRecord:
    if kind is MessageIndex:
        return _message_index(body)
    stream = _StrictStream(io.BytesIO(body))
    try:
        record = kind.read(stream, length) if kind is Message else kind.read(stream)
    except BadRecord as exc:
        raise BadRecord(f"{kind.__name__} record: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - any parse failure of untrusted bytes
        raise BadRecord(f"{kind.__name__} record does not parse "
                        f"({type(exc).__name__}: {exc})") from None
    if stream.count != length:
        raise BadRecord(f"{kind.__name__} record: its fields fill {stream.count} of "
                        f"its {length} bytes")
    if kind is Schema and len(record.data) > budgets.SCHEMA_BYTES:
        raise OverBudget(f"schema {record.name!r} of {len(record.data)} bytes is over the "
                         f"{mib(budgets.SCHEMA_BYTES)} schema budget")
    if kind is Message:
        _check_message_size(len(record.data))
    return record


def _check_message_size(n: int) -> None:
    if n > budgets.LOG_MESSAGE_BYTES:
        raise OverBudget(f"holds a message of {n} bytes, over the "
                         f"{mib(budgets.LOG_MESSAGE_BYTES)} message budget")


def _stream(chunk: Chunk):
    """A reader of the chunk's uncompressed bytes: ``read(n)`` gives at most n bytes."""
    if chunk.compression == "zstd":
        import zstandard

        decompressor = zstandard.ZstdDecompressor(max_window_size=budgets.LOG_CHUNK_BYTES)
        return decompressor.stream_reader(io.BytesIO(chunk.data))
    if chunk.compression == "lz4":
        import lz4.frame

        return lz4.frame.LZ4FrameFile(io.BytesIO(chunk.data), mode="rb")
    if chunk.compression == "":
        return io.BytesIO(chunk.data)
    raise BadRecord(f"unknown chunk compression {chunk.compression!r}")


def _decompress(chunk: Chunk, work: _Work) -> bytes:
    """The chunk's uncompressed data, read in pieces of at most :data:`_PIECE` bytes, each
    counted against the file's total before it is produced."""
    size = chunk.uncompressed_size
    if size > budgets.LOG_CHUNK_BYTES:
        raise OverBudget(f"declares {size} uncompressed bytes, over the "
                         f"{mib(budgets.LOG_CHUNK_BYTES)} chunk budget")
    data = bytearray()
    try:
        with _stream(chunk) as reader:
            while len(data) <= size:  # one byte more than declared shows a lie
                want = min(_PIECE, size + 1 - len(data))
                work.spend(want)
                piece = reader.read(want)
                if not piece:
                    break
                data += piece
    except (BadRecord, Spent):
        raise
    except Exception as exc:  # noqa: BLE001 - corrupt compressed data
        raise BadRecord(f"chunk data does not decompress ({type(exc).__name__}: {exc})") from None
    if len(data) != size:
        raise BadRecord(f"chunk decompresses to {len(data)}{'+' if len(data) > size else ''} "
                        f"bytes, its header says {size}")
    return bytes(data)


def _chunk_contents(chunk: Chunk, work: _Work) -> tuple[list[McapRecord], list[int]]:
    """The schema, channel and message records of a chunk whose CRC checks (else BadRecord),
    and the offset of each message in the uncompressed data."""
    data = _decompress(chunk, work)
    if chunk.uncompressed_crc != 0:
        crc = zlib.crc32(data)
        if crc != chunk.uncompressed_crc:
            raise BadRecord(f"chunk CRC mismatch (recorded {chunk.uncompressed_crc:#010x}, "
                            f"data gives {crc:#010x})")
    out: list[McapRecord] = []
    offsets: list[int] = []
    pos, size = 0, len(data)
    unpack = struct.unpack_from
    room = budgets.LOG_MESSAGES - work.messages
    while pos < size:  # the data passed its CRC: messages take a fast path
        if pos + 9 > size:
            raise BadRecord("chunk data ends inside a record header")
        opcode = data[pos]
        (length,) = unpack("<Q", data, pos + 1)
        end = pos + 9 + length
        if end > size:
            raise BadRecord("a record runs past the end of its chunk")
        if opcode == Opcode.MESSAGE:
            if length < 22:
                raise BadRecord("a message record is shorter than its fixed fields")
            _check_message_size(length - 22)
            if len(offsets) >= room:
                raise Spent(f"more than {budgets.LOG_MESSAGES} messages, over the message "
                            "budget")
            channel_id, sequence, log_time, publish_time = unpack("<HIQQ", data, pos + 9)
            out.append(Message(channel_id=channel_id, sequence=sequence, log_time=log_time,
                               publish_time=publish_time, data=data[pos + 31:end]))
            offsets.append(pos)
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            out.append(_parse_body(_RECORD_TYPES[opcode], data[pos + 9:end], length))
        else:
            raise BadRecord(f"chunk holds a record of opcode 0x{opcode:02x}")
        pos = end
    return out, offsets


_Contents = tuple[list[McapRecord], list[int]]


def _valid_at(buf: bytes, pos: int, work: _Work) -> _Contents | bool:
    """Whether a trustworthy record starts at ``pos``: a chunk that checks (its contents are
    returned), a footer followed by the magic, or a record followed by another record (or
    the end)."""
    work.resync()
    try:
        record, end = _parse_at(buf, pos, work)
        if isinstance(record, Chunk):
            return _chunk_contents(record, work)
        if isinstance(record, Footer):
            return buf[end:end + len(MCAP_MAGIC)] == MCAP_MAGIC
        if end == len(buf):
            return True
        _parse_at(buf, end, work)
        return True
    except BadRecord:
        return False


def _resync(buf: bytes, start: int, work: _Work) -> tuple[int | None, _Contents | None]:
    """The next offset where a valid record starts (None if none), and the contents of the
    chunk there (None if not a chunk)."""
    for match in _CANDIDATE.finditer(buf, start):
        found = _valid_at(buf, match.start(), work)
        if found is not False:
            return match.start(), (found if isinstance(found, tuple) else None)
    return None, None


def scan(buf: bytes) -> Scan:
    """Read every record of an MCAP file held in ``buf`` (which starts with the magic)."""
    out = Scan(size=len(buf))
    try:
        _scan_records(buf, out, _Work())
    except Spent as exc:
        out.lose(out.reached, len(buf), f"reading stopped at byte {out.reached}: {exc}",
                 "budget")
    _check_data_section(buf, out, out.data_end)
    return out


def _scan_records(buf: bytes, out: Scan, work: _Work) -> None:
    pos = len(MCAP_MAGIC)
    summary_start = None  # offset of the first record after DataEnd
    known: _Contents | None = None  # the contents of the chunk resyncing found at pos
    while pos < len(buf):
        out.reached = pos
        work.record()
        try:
            record, end = _parse_at(buf, pos)
        except OverBudget as exc:
            end = pos + 9 + struct.unpack_from("<Q", buf, pos + 1)[0]
            out.lose(pos, end, f"record at byte {pos}: {exc}", "budget")
            pos = end
            continue
        except BadRecord as exc:
            nxt, known = _resync(buf, pos + 1, work)
            out.lose(pos, nxt if nxt is not None else len(buf), str(exc))
            if nxt is None:
                break
            pos = nxt
            continue
        if isinstance(record, Chunk):
            try:
                inner, offsets = known if known is not None else _chunk_contents(record, work)
            except OverBudget as exc:
                out.lose(pos, end, f"chunk at byte {pos} {exc}", "budget")
                pos = end
                continue
            except BadRecord as exc:
                kind = "crc" if "CRC" in str(exc) else "lost"
                out.lose(pos, end, f"chunk: {exc}", kind)
                pos = end
                continue
            finally:
                known = None
            work.add_messages(len(offsets))
            out.chunk_records.extend((pos, r) for r in inner)
            out.message_offsets[pos] = offsets
            times = [r.log_time for r in inner if isinstance(r, Message)]
            span = (min(times), max(times)) if times else (0, 0)
            if span != (record.message_start_time, record.message_end_time):
                out.problems.append(Problem(
                    "inconsistent", pos, end, f"chunk header says its messages span "
                    f"{record.message_start_time}..{record.message_end_time} ns, they span "
                    f"{span[0]}..{span[1]} ns (the messages are used)"))
        elif isinstance(record, Message):
            work.add_messages(1)
        recorded = struct.unpack_from("<I", buf, end - 4)[0] \
            if isinstance(record, Attachment) else 0  # mcap's Attachment drops its CRC
        if recorded:
            crc = zlib.crc32(buf[pos + 9:end - 4])  # every field before the CRC
            if crc != recorded:
                out.lose(pos, end, f"attachment {record.name!r}: CRC mismatch (recorded "
                                   f"{recorded:#010x}, bytes give {crc:#010x})", "crc")
                pos = end
                continue
        if isinstance(record, DataEnd):
            out.data_end = (pos, record)
            summary_start = end
        out.records.append((pos, record))
        pos = end
        if isinstance(record, Footer):
            out.footer = record
            tail = buf[pos:]
            if tail[:len(MCAP_MAGIC)] == MCAP_MAGIC:
                out.closed = True
                if len(tail) > len(MCAP_MAGIC):
                    out.lose(pos + len(MCAP_MAGIC), len(buf), "bytes after the closing magic")
            else:
                out.lose(pos, len(buf), "the closing magic is cut or damaged")
            _check_summary(buf, out, pos - 29, summary_start)
            break


def _check_data_section(buf: bytes, out: Scan, data_end: tuple[int, DataEnd] | None) -> None:
    if data_end is None:
        return
    pos, record = data_end
    if record.data_section_crc == 0:
        out.problems.append(Problem("unverified", 0, pos, "the writer recorded no data "
                                    "section CRC: header and metadata cannot be verified"))
        return
    crc = zlib.crc32(buf[:pos])
    if crc != record.data_section_crc:
        out.lose(0, pos, f"data section CRC mismatch (recorded {record.data_section_crc:#010x}, "
                         f"bytes give {crc:#010x}): a header, metadata or index record in "
                         "these bytes was changed", "crc")
    else:
        out.data_verified = True


def _check_summary(buf: bytes, out: Scan, footer_pos: int, summary_start: int | None) -> None:
    footer = out.footer
    if footer.summary_start == 0:
        return
    if summary_start is not None and footer.summary_start != summary_start:
        out.problems.append(Problem("inconsistent", footer_pos, footer_pos + 29,
                                    f"footer says the summary starts at byte "
                                    f"{footer.summary_start}, it starts at {summary_start}"))
        return
    if footer.summary_crc == 0:
        out.problems.append(Problem("unverified", footer.summary_start, footer_pos,
                                    "the writer recorded no summary CRC"))
        return
    crc = zlib.crc32(buf[footer.summary_start:footer_pos + 25])
    if crc != footer.summary_crc:
        out.lose(footer.summary_start, footer_pos + 29,
                 f"summary CRC mismatch (recorded {footer.summary_crc:#010x}, bytes give "
                 f"{crc:#010x})", "crc")
    else:
        out.summary_verified = True


def summary_records(out: Scan) -> list[McapRecord]:
    """The records of the summary section (after DataEnd), if its CRC checks; else []."""
    if not out.summary_verified:
        return []
    seen_end = False
    found = []
    for _, record in out.records:
        if isinstance(record, DataEnd):
            seen_end = True
        elif seen_end and isinstance(record, _SUMMARY_KINDS):
            found.append(record)
    return found
