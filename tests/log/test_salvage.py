"""Incomplete logs: a killed run, truncated copies, and files that are not MCAP at all."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.exceptions import McapError
from mcap.reader import make_reader

from emds_lab.log import LogReadError, RunLogger, read_run

from .helpers import loop_state

KILL_WRITER = Path(__file__).with_name("kill_writer.py")


def _killed_run(path: Path, write_s: float, stall_s: float, interval: float) -> dict:
    proc = subprocess.run([sys.executable, str(KILL_WRITER), str(path), str(write_s),
                           str(stall_s), str(interval)], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    return json.loads(proc.stdout)


def _assert_prefix(run_log, n_written: int) -> list:
    msgs = run_log.messages("/loop_state")
    assert [m["extra"]["i"] for _, m in msgs] == list(range(len(msgs)))  # no gap, no reorder
    assert len(msgs) <= n_written
    return msgs


def test_killed_run_loses_at_most_about_one_second(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    info = _killed_run(path, write_s=2.95, stall_s=0.0, interval=1.0)  # worst phase: ~0.95 s
    with open(path, "rb") as fh, pytest.raises(McapError):  # really broken for mcap itself
        make_reader(fh).get_summary()
    run_log = read_run(path)
    assert run_log.salvaged and run_log.salvage_note
    assert run_log.metadata == {"config": {"seed": "1"}}
    msgs = _assert_prefix(run_log, info["n_written"])
    assert len(msgs) > 0
    lost_s = info["last_t"] - msgs[-1][0]
    assert 0.0 <= lost_s <= 1.2, f"lost {lost_s:.3f} s of messages"


def test_killed_run_that_stalls_keeps_everything_written(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    info = _killed_run(path, write_s=0.3, stall_s=1.0, interval=0.4)
    run_log = read_run(path)
    assert run_log.salvaged
    msgs = _assert_prefix(run_log, info["n_written"])
    assert len(msgs) == info["n_written"]  # the background flush closed the last chunk


def _complete_file(path: Path, n: int = 600) -> bytes:
    with RunLogger(path, chunk_size=2048) as log:
        log.add_metadata("config", {"seed": "3"})
        for i in range(n):
            log.write("/loop_state", "emds_lab.LoopState", loop_state(i * 1e-3, i), i * 1e-3)
        log.write("/metrics", "emds_lab.Metrics", {"done": True}, n * 1e-3)
    return path.read_bytes()


def test_truncated_copies_are_salvaged_as_prefixes(tmp_path: Path) -> None:
    data = _complete_file(tmp_path / "full.mcap")
    full = read_run(tmp_path / "full.mcap")
    assert not full.salvaged and full.n_messages == 601
    reference = full.messages("/loop_state")
    cuts = [8, 9, 40, len(data) // 7, len(data) // 3, len(data) // 2 + 13, 4 * len(data) // 5,
            len(data) - 300, len(data) - 9, len(data) - 1]
    counts = []
    for cut in cuts:
        part = tmp_path / f"cut_{cut}.mcap"
        part.write_bytes(data[:cut])
        run_log = read_run(part)
        assert run_log.salvaged, cut
        msgs = run_log.messages("/loop_state") if "/loop_state" in run_log.topics() else []
        assert msgs == reference[:len(msgs)], cut
        counts.append(run_log.n_messages)
    assert counts == sorted(counts)  # more bytes never recover fewer messages
    assert 0 < counts[4] < 601
    assert counts[-1] == 601  # only the closing magic missing: everything is there


def test_corrupted_chunk_loses_only_that_chunk(tmp_path: Path) -> None:
    data = bytearray(_complete_file(tmp_path / "full.mcap"))
    mid = len(data) // 2
    data[mid:mid + 16] = bytes(16)  # garbage in the middle
    (tmp_path / "bad.mcap").write_bytes(bytes(data))
    run_log = read_run(tmp_path / "bad.mcap")
    assert run_log.salvaged and run_log.damaged and 0 < run_log.n_messages < 601
    assert run_log.lost_messages == 601 - run_log.n_messages
    lost = [p for p in run_log.problems if p["kind"] in ("lost", "crc")]
    assert lost and lost[0]["start"] <= mid < lost[0]["end"]
    ref = read_run(tmp_path / "full.mcap").messages("/loop_state")
    msgs = run_log.messages("/loop_state")
    assert msgs[-1] == ref[-1]  # chunks after the damage are read too
    assert all(m in ref for m in msgs) and msgs == sorted(msgs, key=lambda m: m[0])
    assert run_log.messages("/metrics") == read_run(tmp_path / "full.mcap").messages("/metrics")


@pytest.mark.parametrize("content, expected", [
    (b"", "empty"),
    (b"\x89MCA", "cut inside the MCAP magic"),
    (b"hello, this is not mcap at all", "not an MCAP file"),
    (b"PK\x03\x04" + bytes(100), "not an MCAP file"),
])
def test_non_mcap_files_raise_log_read_error_naming_the_path(tmp_path: Path, content: bytes,
                                                             expected: str) -> None:
    path = tmp_path / "weird.mcap"
    path.write_bytes(content)
    with pytest.raises(LogReadError, match=expected) as info:
        read_run(path)
    assert str(path) in str(info.value) and info.value.path == path


def test_missing_paths_raise_log_read_error(tmp_path: Path) -> None:
    with pytest.raises(LogReadError, match="no such file") as info:
        read_run(tmp_path / "nope.mcap")
    assert "nope.mcap" in str(info.value)
    with pytest.raises(LogReadError, match="has no run.mcap") as info:
        read_run(tmp_path)
    assert str(tmp_path) in str(info.value)
