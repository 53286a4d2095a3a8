"""Make hostile copies of a real run log: another config, edited or dropped messages.

Independent of emds_lab's own reader and writer (mcap's reader and Writer only), so the
same crafted files can be replayed by any version of emds_lab.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Callable
from pathlib import Path

from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType, Writer

MAGIC = b"\x89MCAP0\r\n"

Edit = Callable[[str, float, dict], dict | None]  # (topic, t, message) -> message or None
RawEdit = Callable[[str, float, bytes], bytes | None]  # (topic, t, data) -> data or None


def read_all(path: Path) -> tuple[dict, list[tuple]]:
    """(metadata by name, [(topic, schema, channel, data, log_time)]) of an intact file."""
    with path.open("rb") as fh:
        reader = make_reader(fh)
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        messages = [(channel.topic, schema, channel, message.data, message.log_time)
                    for schema, channel, message in reader.iter_messages(log_time_order=False)]
    return metadata, messages


def rewrite(src: Path, dst: Path, config_yaml: str | None = None, edit: Edit | None = None,
            metadata: dict | None = None, edit_raw: RawEdit | None = None,
            extra_metadata: list[tuple[str, dict]] = (),
            extra_messages: list[tuple[str, str, int, bytes]] = ()) -> Path:
    """Copy a run log with another config text, or messages changed/dropped by ``edit``
    (JSON messages as dicts) or ``edit_raw`` (any message's bytes).

    ``metadata`` replaces records by name; ``extra_metadata`` adds records after them (a
    name may repeat). ``extra_messages``: ``(topic, like_topic, log_time_ns, data)`` adds
    messages on ``topic`` with the schema and encoding of the log's ``like_topic``.
    """
    meta, messages = read_all(src)
    likes = {topic: (schema, channel) for topic, schema, channel, _, _ in messages}
    messages = messages + [(topic, *likes[like], data, log_time)
                           for topic, like, log_time, data in extra_messages]
    if config_yaml is not None:
        meta["config"] = {"yaml": config_yaml}
    if metadata is not None:
        meta.update(metadata)
    dst.parent.mkdir(parents=True, exist_ok=True)
    with dst.open("wb") as fh:
        writer = Writer(fh, chunk_size=64 * 1024, compression=CompressionType.ZSTD)
        writer.start(profile="", library="hostile-test")
        for name, data in [*meta.items(), *extra_metadata]:
            writer.add_metadata(name, data)
        schemas: dict[str, int] = {}
        channels: dict[str, int] = {}
        for topic, schema, channel, data, log_time in messages:
            if edit is not None and channel.message_encoding == "json":
                message = edit(topic, log_time / 1e9, json.loads(data))
                if message is None:
                    continue
                data = json.dumps(message).encode()
            if edit_raw is not None:
                data = edit_raw(topic, log_time / 1e9, data)
                if data is None:
                    continue
            if schema.name not in schemas:
                schemas[schema.name] = writer.register_schema(schema.name, schema.encoding,
                                                              schema.data)
            if topic not in channels:
                channels[topic] = writer.register_channel(topic, channel.message_encoding,
                                                          schemas[schema.name])
            writer.add_message(channels[topic], log_time=log_time, data=data,
                               publish_time=log_time)
        writer.finish()
    return dst


def records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, end, opcode) of every top-level record of an intact MCAP file."""
    out, pos = [], len(MAGIC)
    while pos + 9 <= len(data) - len(MAGIC):
        opcode = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        out.append((pos, pos + 9 + length, opcode))
        pos += 9 + length
    return out


def chunk_messages(data: bytes) -> dict[int, set[tuple[int, int, bytes]]]:
    """For each chunk offset: its messages as (channel id, log time, data)."""
    from io import BytesIO

    from mcap.stream_reader import StreamReader

    out: dict[int, set] = {}
    offsets = [o for o, _, op in records(data) if op == 0x06]
    chunks = [r for r in StreamReader(BytesIO(data), emit_chunks=True).records
              if isinstance(r, Chunk)]
    for offset, chunk in zip(offsets, chunks, strict=True):
        out[offset] = {(m.channel_id, m.log_time, m.data) for m in breakup_chunk(chunk)
                       if isinstance(m, Message)}
    return out


def message_set(run_log) -> set[tuple[str, float, bytes]]:
    """Every message a RunLog holds, as (topic, t, raw bytes)."""
    return {(topic, ns, raw) for topic in run_log.topics() for ns, raw in run_log._raw[topic]}
