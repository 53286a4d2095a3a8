"""Damaged copies of a real run log: byte flips in every chunk and record kind, and
truncations, chosen by hypothesis over the bytes of a real fig1a log (issue 10).

For each damaged file, reading it must not raise, must return no message that was not in
the original, must recover at least every message outside the damaged chunk, must report
the damage (bytes lost or a CRC mismatch), and must take bounded time.
"""

from __future__ import annotations

import json
import time
from io import BytesIO
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from emds_lab.log import read_run

from .hostile import chunk_messages, message_set, records

FIXTURE = [HealthCheck.function_scoped_fixture]  # tmp_path is only a scratch folder
SECONDS = 10  # generous: an intact read of this file takes milliseconds
OPCODE_NAMES = {0x01: "header", 0x02: "footer", 0x03: "schema", 0x04: "channel",
                0x06: "chunk", 0x07: "message_index", 0x08: "chunk_index",
                0x0B: "statistics", 0x0C: "metadata", 0x0D: "metadata_index",
                0x0E: "summary_offset", 0x0F: "data_end"}


class Reference:
    """The intact log, its records and which messages each chunk holds."""

    def __init__(self, path: Path) -> None:
        self.data = path.read_bytes()
        self.log = read_run(path)
        self.messages = message_set(self.log)
        self.records = records(self.data)
        by_chunk = chunk_messages(self.data)
        summary = make_reader(BytesIO(self.data)).get_summary()
        topic_of = {cid: ch.topic for cid, ch in summary.channels.items()}
        self.chunk_messages = {o: {(topic_of[c], t, d) for c, t, d in msgs}
                               for o, msgs in by_chunk.items()}
        self.chunks = [(o, e) for o, e, op in self.records if op == 0x06]

    def outside_chunk(self, pos: int) -> set:
        """Messages not in the chunk that holds byte ``pos`` (all, if none does)."""
        for start, end in self.chunks:
            if start <= pos < end:
                return self.messages - self.chunk_messages[start]
        return self.messages

    def before(self, cut: int) -> set:
        """Messages of the chunks that end at or before byte ``cut``."""
        out = set()
        for start, end in self.chunks:
            if end <= cut:
                out |= self.chunk_messages[start]
        return out


@pytest.fixture(scope="module")
def ref(fig1a_run) -> Reference:
    return Reference(fig1a_run / "run.mcap")


def _read(data: bytes, tmp: Path):
    path = tmp / "damaged.mcap"
    path.write_bytes(data)
    start = time.monotonic()
    run_log = read_run(path)
    assert time.monotonic() - start < SECONDS
    return run_log


def _check_flip(ref: Reference, pos: int, xor: int, tmp: Path) -> None:
    data = bytearray(ref.data)
    data[pos] ^= xor
    run_log = _read(bytes(data), tmp)
    got = message_set(run_log)
    assert got <= ref.messages, f"flip at {pos}: messages that were never written"
    missing = ref.outside_chunk(pos) - got
    assert not missing, f"flip at {pos}: lost {len(missing)} messages outside the damaged chunk"
    assert run_log.salvaged and run_log.problems, f"flip at {pos} went unreported"
    assert any(p["kind"] in ("lost", "crc", "inconsistent") for p in run_log.problems)


def test_the_reference_is_intact(ref):
    assert not ref.log.salvaged and len(ref.chunks) >= 2
    kinds = {OPCODE_NAMES.get(op) for _, _, op in ref.records}
    assert {"chunk", "message_index", "metadata", "schema", "channel", "chunk_index",
            "statistics", "footer", "data_end", "summary_offset"} <= kinds


@pytest.mark.parametrize("where", ["opcode", "length", "body_start", "body_middle", "last",
                                   "chunk_size"])
def test_a_flip_in_every_record(ref, where, tmp_path):
    """One flipped byte in every top-level record, at several places in it (chunk_size: a
    chunk claiming terabytes of data, which must not make the later chunks unreadable)."""
    for start, end, opcode in ref.records:
        if where == "chunk_size" and opcode != 0x06:
            continue
        pos = {"opcode": start, "length": start + 1, "body_start": start + 9,
               "body_middle": (start + 9 + end) // 2, "last": end - 1,
               "chunk_size": start + 9 + 16 + 5}[where]
        if pos < end:
            _check_flip(ref, pos, 0xFF, tmp_path)


def test_a_flip_in_the_magic_bytes(ref, tmp_path):
    _check_flip(ref, len(ref.data) - 3, 0x01, tmp_path)  # the closing magic


@settings(max_examples=150, deadline=None, suppress_health_check=FIXTURE)
@given(data=st.data())
def test_random_byte_flips(ref, data, tmp_path):
    pos = data.draw(st.integers(8, len(ref.data) - 1), label="offset")
    xor = data.draw(st.integers(1, 255), label="xor")
    _check_flip(ref, pos, xor, tmp_path)


@settings(max_examples=25, deadline=None, suppress_health_check=FIXTURE)
@given(data=st.data())
def test_random_garbage_runs(ref, data, tmp_path):
    """A run of garbage bytes (a bad sector): everything outside the chunks it touches."""
    pos = data.draw(st.integers(8, len(ref.data) - 64), label="offset")
    junk = data.draw(st.binary(min_size=2, max_size=64), label="junk")
    damaged = bytearray(ref.data)
    damaged[pos:pos + len(junk)] = junk
    if bytes(damaged) == ref.data:
        return
    run_log = _read(bytes(damaged), tmp_path)
    got = message_set(run_log)
    assert got <= ref.messages
    lo, hi = pos, pos + len(junk)
    touched = {s for s, e in ref.chunks if s < hi and lo < e}
    keep = ref.messages - set().union(*(ref.chunk_messages[s] for s in touched))
    assert keep <= got
    assert run_log.salvaged and run_log.problems


@settings(max_examples=60, deadline=None, suppress_health_check=FIXTURE)
@given(data=st.data())
def test_truncations(ref, data, tmp_path):
    cut = data.draw(st.integers(8, len(ref.data) - 1), label="cut")
    run_log = _read(ref.data[:cut], tmp_path)
    got = message_set(run_log)
    assert got <= ref.messages
    assert ref.before(cut) <= got, f"cut at {cut}: lost messages of complete chunks"
    assert run_log.salvaged


def test_damage_is_reported_by_summary_json_and_check(ref, tmp_path, cli):
    first_chunk = ref.chunks[0]
    data = bytearray(ref.data)
    data[(first_chunk[0] + first_chunk[1]) // 2] ^= 0x55
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    proc = cli("emds_lab.cli.replay", str(bad), "--summary", "--json", timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["salvaged"] and out["damaged"]
    lost = [p for p in out["problems"] if p["kind"] in ("lost", "crc")]
    assert lost and lost[0]["start"] == first_chunk[0] and lost[0]["end"] == first_chunk[1]
    assert out["recovered_messages"] == len(ref.messages - ref.chunk_messages[first_chunk[0]])
    assert out["lost_messages"] == len(ref.chunk_messages[first_chunk[0]])
    assert out["topics"]["/metrics"]["count"] == 1  # the later chunks were read
    text = cli("emds_lab.cli.replay", str(bad), timeout=120)
    assert text.returncode == 0 and f"bytes {first_chunk[0]}..{first_chunk[1]}" in text.stdout
    check = cli("emds_lab.cli.replay", str(bad), "--check", "--json", timeout=300)
    assert check.returncode == 1, check.stderr
    result = json.loads(check.stdout)
    assert result["check"]["ok"] is False and result["check"]["damaged"] is True
    assert result["problems"] and result["check"]["lost_messages"] > 0


def test_an_attachment_crc_mismatch_is_reported(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "attached.mcap"
    with path.open("wb") as fh:
        writer = Writer(fh)
        writer.start(profile="", library="hostile-test")
        writer.add_attachment(create_time=1, log_time=2, name="notes.txt",
                              media_type="text/plain", data=b"hello attachment")
        schema = writer.register_schema("emds_lab.Metrics", "jsonschema", b"{}")
        channel = writer.register_channel("/metrics", "json", schema)
        writer.add_message(channel, log_time=0, publish_time=0, data=b'{"ok": true}')
        writer.finish()
    data = bytearray(path.read_bytes())
    assert not read_run(path).damaged
    data[data.index(b"hello attachment")] ^= 0x20
    path.write_bytes(bytes(data))
    run_log = read_run(path)
    crc = [p for p in run_log.problems if p["kind"] == "crc"]
    assert crc and "attachment 'notes.txt'" in crc[0]["what"]
    assert run_log.n_messages == 1
