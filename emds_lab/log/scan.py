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

Bounded work: a chunk is decompressed to at most its declared size and at most
:data:`MAX_CHUNK_BYTES`; every read is checked against the bytes that are there.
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

MCAP_MAGIC = b"\x89MCAP0\r\n"
#: Largest decompressed chunk read (emds_lab writes 256 KiB chunks).
MAX_CHUNK_BYTES = 256 * 2**20
#: Largest total of decompressed chunk data read from one file.
MAX_TOTAL_BYTES = 4 * 2**30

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

    kind: str  # "lost" | "crc" | "inconsistent" | "unverified"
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

    def lose(self, start: int, end: int, what: str, kind: str = "lost") -> None:
        self.problems.append(Problem(kind, start, end, what))


def _parse_at(buf: bytes, pos: int) -> tuple[McapRecord, int]:
    """The record starting at ``pos`` and the offset after it (BadRecord if none)."""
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
    return record


def _decompress(chunk: Chunk) -> bytes:
    size = chunk.uncompressed_size
    if size > MAX_CHUNK_BYTES:
        raise BadRecord(f"chunk claims {size} uncompressed bytes (limit {MAX_CHUNK_BYTES})")
    try:
        if chunk.compression == "zstd":
            import zstandard

            with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(chunk.data)) as reader:
                data = reader.read(size + 1)
        elif chunk.compression == "lz4":
            import lz4.frame

            data = lz4.frame.LZ4FrameDecompressor().decompress(chunk.data, max_length=size + 1)
        elif chunk.compression == "":
            data = chunk.data
        else:
            raise BadRecord(f"unknown chunk compression {chunk.compression!r}")
    except BadRecord:
        raise
    except Exception as exc:  # noqa: BLE001 - corrupt compressed data
        raise BadRecord(f"chunk data does not decompress ({type(exc).__name__}: {exc})") from None
    if len(data) != size:
        raise BadRecord(f"chunk decompresses to {len(data)} bytes, its header says {size}")
    return data


def chunk_contents(chunk: Chunk) -> list[McapRecord]:
    """The schema, channel and message records of a chunk whose CRC checks (else BadRecord)."""
    return _chunk_contents(chunk)[0]


def _chunk_contents(chunk: Chunk) -> tuple[list[McapRecord], list[int]]:
    """:func:`chunk_contents` and the offset of each message in the uncompressed data."""
    data = _decompress(chunk)
    if chunk.uncompressed_crc != 0:
        crc = zlib.crc32(data)
        if crc != chunk.uncompressed_crc:
            raise BadRecord(f"chunk CRC mismatch (recorded {chunk.uncompressed_crc:#010x}, "
                            f"data gives {crc:#010x})")
    out: list[McapRecord] = []
    offsets: list[int] = []
    pos, size = 0, len(data)
    unpack = struct.unpack_from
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


def _valid_at(buf: bytes, pos: int) -> bool:
    """Whether a trustworthy record starts at ``pos``: a chunk that checks, a footer
    followed by the magic, or a record followed by another record (or the end)."""
    try:
        record, end = _parse_at(buf, pos)
        if isinstance(record, Chunk):
            chunk_contents(record)
            return True
        if isinstance(record, Footer):
            return buf[end:end + len(MCAP_MAGIC)] == MCAP_MAGIC
        if end == len(buf):
            return True
        _parse_at(buf, end)
        return True
    except BadRecord:
        return False


def _resync(buf: bytes, start: int) -> int | None:
    for match in _CANDIDATE.finditer(buf, start):
        if _valid_at(buf, match.start()):
            return match.start()
    return None


def scan(buf: bytes) -> Scan:
    """Read every record of an MCAP file held in ``buf`` (which starts with the magic)."""
    out = Scan(size=len(buf))
    pos, total = len(MCAP_MAGIC), 0
    summary_start = None  # offset of the first record after DataEnd
    data_end: tuple[int, DataEnd] | None = None
    while pos < len(buf):
        try:
            record, end = _parse_at(buf, pos)
        except BadRecord as exc:
            nxt = _resync(buf, pos + 1)
            out.lose(pos, nxt if nxt is not None else len(buf), str(exc))
            if nxt is None:
                break
            pos = nxt
            continue
        if isinstance(record, Chunk):
            try:
                if total + record.uncompressed_size > MAX_TOTAL_BYTES:
                    raise BadRecord(f"more than {MAX_TOTAL_BYTES} bytes of chunk data")
                inner, offsets = _chunk_contents(record)
                total += record.uncompressed_size  # checked: it decompressed to that
            except BadRecord as exc:
                kind = "crc" if "CRC" in str(exc) else "lost"
                out.lose(pos, end, f"chunk: {exc}", kind)
                pos = end
                continue
            out.chunk_records.extend((pos, r) for r in inner)
            out.message_offsets[pos] = offsets
            times = [r.log_time for r in inner if isinstance(r, Message)]
            span = (min(times), max(times)) if times else (0, 0)
            if span != (record.message_start_time, record.message_end_time):
                out.problems.append(Problem(
                    "inconsistent", pos, end, f"chunk header says its messages span "
                    f"{record.message_start_time}..{record.message_end_time} ns, they span "
                    f"{span[0]}..{span[1]} ns (the messages are used)"))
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
            data_end = (pos, record)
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
    _check_data_section(buf, out, data_end)
    return out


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
