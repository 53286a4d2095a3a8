"""MCAP files written byte by byte (records from the MCAP specification), for hostile tests.

Independent of mcap's writer and of emds_lab's, so a file can hold what no writer would:
chunks that lie about their size or CRC, records hidden in compressed data, schemas of any
shape.
"""

from __future__ import annotations

import struct
import zlib

MAGIC = b"\x89MCAP0\r\n"


def record(opcode: int, body: bytes) -> bytes:
    return bytes([opcode]) + struct.pack("<Q", len(body)) + body


def string(text: str | bytes) -> bytes:
    data = text.encode() if isinstance(text, str) else text
    return struct.pack("<I", len(data)) + data


def header() -> bytes:
    return record(0x01, string("") + string("hostile-test"))


def schema(schema_id: int, name: str, encoding: str, data: bytes) -> bytes:
    return record(0x03, struct.pack("<H", schema_id) + string(name) + string(encoding)
                  + string(data))


def channel(channel_id: int, schema_id: int, topic: str, encoding: str) -> bytes:
    return record(0x04, struct.pack("<HH", channel_id, schema_id) + string(topic)
                  + string(encoding) + struct.pack("<I", 0))


def message(channel_id: int, log_time: int, data: bytes, sequence: int = 0) -> bytes:
    return record(0x05, struct.pack("<HIQQ", channel_id, sequence, log_time, log_time) + data)


def chunk(records: bytes, compression: str = "zstd", *, declared: int | None = None,
          crc: int | None = None, data: bytes | None = None, start: int = 0,
          end: int = 0) -> bytes:
    """A chunk of ``records``; ``declared``, ``crc`` and ``data`` override what it says."""
    if data is None:
        data = compress(records, compression)
    size = len(records) if declared is None else declared
    crc = zlib.crc32(records) if crc is None else crc
    return record(0x06, struct.pack("<QQQI", start, end, size, crc) + string(compression)
                  + struct.pack("<Q", len(data)) + data)


def compress(data: bytes, compression: str = "zstd") -> bytes:
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdCompressor(level=3).compress(data)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.compress(data)
    return data


def zeros_frame(n: int, compression: str = "zstd", prefix: bytes = b"") -> bytes:
    """A compressed frame of ``prefix`` and zero bytes, ``n`` in all, made piece by piece."""
    if compression == "lz4":
        import lz4.frame

        comp = lz4.frame.LZ4FrameCompressor()
        out = [comp.begin(), comp.compress(prefix)]
    else:
        import zstandard

        comp = zstandard.ZstdCompressor(level=3).compressobj(size=n)
        out = [comp.compress(prefix)]
    piece = bytes(2**20)
    for start in range(len(prefix), n, len(piece)):
        out.append(comp.compress(piece[:min(len(piece), n - start)]))
    out.append(comp.flush())
    return b"".join(out)


def zeros_crc(n: int, prefix: bytes = b"") -> int:
    """The CRC of ``prefix`` and zero bytes, ``n`` in all."""
    crc, piece = zlib.crc32(prefix), bytes(2**20)
    for start in range(len(prefix), n, len(piece)):
        crc = zlib.crc32(piece[:min(len(piece), n - start)], crc)
    return crc


def skippable_frame(payload: bytes) -> bytes:
    """A zstd skippable frame (decoders skip its payload)."""
    return struct.pack("<II", 0x184D2A50, len(payload)) + payload


def finish(body: bytes) -> bytes:
    """A whole file: magic, header, ``body``, an empty data end and footer, magic."""
    return (MAGIC + header() + body + record(0x0F, struct.pack("<I", 0))
            + record(0x02, struct.pack("<QQI", 0, 0, 0)) + MAGIC)
