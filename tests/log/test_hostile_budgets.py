"""Small hostile files that declare huge work: every reader stays within its budgets.

Each case is a file of a few KB (at most about 1 MB) built byte by byte, replayed by the real
command line in a subprocess that is watched while it runs: it must end within
:data:`SECONDS` (it is killed otherwise), its peak resident memory (polled) must stay under
:data:`PEAK_BYTES`, and it must end with the expected exit code and, for a file over a
budget, exactly one line on stderr naming the file and the budget, no traceback. The
learned-model loaders are run the same way through ``emds-lab task=rollout``.
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import psutil
import pytest
from google.protobuf import descriptor_pb2

from emds_lab import budgets
from emds_lab.learning import load_artifact, load_demonstrations
from emds_lab.learning.activation_learning import load_activation_samples
from emds_lab.learning.errors import DataError, read_npz
from emds_lab.log import read_run

from . import mcap_bytes as mb

SECONDS = 10  # per replay (an intact 30-s trial's log replays in about 2 s)
LOADER_SECONDS = 30  # per emds-lab run (Hydra, the simulator and the learners start first)
PEAK_BYTES = 1.5e9
REPO = Path(__file__).resolve().parents[2]
MIB = 2**20


def _run(args: list[str], limit: float, label: str) -> tuple[int, str, str, float, int]:
    """Run a command line, polling its memory; (exit code, stdout, stderr, seconds, peak)."""
    env = {**os.environ, "MPLBACKEND": "Agg", "HYDRA_FULL_ERROR": "0",
           "OPENBLAS_NUM_THREADS": "1"}
    start = time.monotonic()
    proc = subprocess.Popen([sys.executable, *args], cwd=REPO, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    watched, peak = psutil.Process(proc.pid), 0
    out: list[str] = []

    import threading

    reader = threading.Thread(target=lambda: out.extend(proc.communicate()), daemon=True)
    reader.start()
    while proc.poll() is None:
        try:
            peak = max(peak, watched.memory_info().rss)
        except psutil.Error:
            pass
        if time.monotonic() - start > limit or peak > PEAK_BYTES:
            proc.kill()
            reader.join()
            pytest.fail(f"{' '.join(args[-3:])}: killed after {time.monotonic() - start:.1f} s "
                        f"at {peak / 1e6:.0f} MB resident (limits {limit} s, "
                        f"{PEAK_BYTES / 1e6:.0f} MB)")
        time.sleep(0.02)
    reader.join()
    seconds = time.monotonic() - start
    print(f"{label}: {seconds:.1f} s, peak {peak / 1e6:.0f} MB, exit {proc.returncode}")
    return proc.returncode, out[0], out[1], seconds, peak


def replay(path: Path, *flags: str) -> tuple[int, str, str]:
    code, out, err, _, _ = _run(["-m", "emds_lab.cli.replay", str(path), *flags], SECONDS,
                                f"replay {path.parent.name}/{path.name} {flags[0]}")
    assert "Traceback" not in err, err[-2000:]
    return code, out, err


def assert_over_budget(path: Path, code: int, err: str, *words: str) -> str:
    """Exit 2 and one stderr line naming the file and the budget; returns the line."""
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, err[-2000:]
    assert len(lines) == 1, err[-2000:]
    line = lines[0]
    assert line.startswith(f"emds-lab-replay: {path.name}: "), line
    assert "budget" in line and all(w in line for w in words), line
    return line


# --- files ---------------------------------------------------------------------------------

METRICS = mb.schema(1, "emds_lab.Metrics", "jsonschema", b"{}") + mb.channel(1, 1, "/metrics",
                                                                             "json")


def intact_chunk() -> bytes:
    """A chunk holding one readable /metrics message, read before any damage."""
    return mb.chunk(METRICS + mb.message(1, 1, b'{"ok": true}'), start=1, end=1)


def write(tmp: Path, name: str, body: bytes, limit: int = 1_000_000) -> Path:
    path = tmp / name
    path.write_bytes(mb.finish(body))
    assert path.stat().st_size < limit
    return path


def descriptor_set(depth: int, width: int, self_reference: bool = False) -> bytes:
    """``emds_lab.Metrics`` nesting ``depth`` message types of ``width`` fields each (the last
    type is empty); with ``self_reference``, Metrics holds a field of its own type."""
    proto = descriptor_pb2.FileDescriptorProto(name="bomb.proto", package="emds_lab",
                                               syntax="proto3")
    names = ["Metrics"] + [f"L{i}" for i in range(1, depth + 1)]
    for i, name in enumerate(names):
        message = proto.message_type.add(name=name)
        if i == depth:
            break
        for j in range(width):
            message.field.add(name=f"f{j}", number=j + 1, type=11, label=1,
                              type_name=f".emds_lab.{names[i + 1]}")
    if self_reference:
        proto.message_type[0].field.add(name="me", number=width + 1, type=11, label=1,
                                        type_name=".emds_lab.Metrics")
    return descriptor_pb2.FileDescriptorSet(file=[proto]).SerializeToString()


def protobuf_metrics(tmp: Path, name: str, schema_data: bytes) -> Path:
    records = (mb.schema(1, "emds_lab.Metrics", "protobuf", schema_data)
               + mb.channel(1, 1, "/metrics", "protobuf") + mb.message(1, 1, b""))
    return write(tmp, name, mb.chunk(records, start=1, end=1))


# --- protobuf schemas ----------------------------------------------------------------------

def test_an_empty_message_of_a_deep_wide_schema_decodes_at_once(tmp_path):
    """6 levels of 16 fields: filling in every unset sub-message would make 16.7 M dicts."""
    path = protobuf_metrics(tmp_path, "bomb.mcap", descriptor_set(6, 16))
    assert path.stat().st_size < 4096
    code, out, err = replay(path, "--summary", "--json")
    assert code == 0, err
    metrics = json.loads(out)["metrics"]
    assert metrics == {f"f{j}": None for j in range(16)}


@pytest.mark.parametrize("shape, words", [
    ((budgets.SCHEMA_DEPTH + 10, 2, False), ("nest more than", "schema-depth")),
    ((2, budgets.SCHEMA_FIELDS + 1, False), (f"{budgets.SCHEMA_FIELDS + 1} fields",)),
    ((2, 2, True), ("contains itself",)),
])
def test_a_schema_over_a_budget_is_refused_and_the_rest_summarised(tmp_path, shape, words):
    path = protobuf_metrics(tmp_path, "schema.mcap", descriptor_set(*shape))
    code, out, err = replay(path, "--summary")
    line = assert_over_budget(path, code, err, "topic '/metrics'", *words)
    assert "messages  1" in out and "/metrics" in out
    assert "cannot be decoded" in out and words[0] in out and line


def test_a_schema_record_over_the_schema_budget_is_lost(tmp_path):
    big = mb.schema(2, "foxglove.Log", "protobuf", bytes(budgets.SCHEMA_BYTES + 1))
    path = tmp_path / "schema.mcap"
    path.write_bytes(mb.finish(intact_chunk() + mb.chunk(big)))
    code, out, err = replay(path, "--summary")
    assert_over_budget(path, code, err, f"{budgets.SCHEMA_BYTES + 1} bytes",
                       "1 MiB schema budget")
    assert "messages  1" in out


# --- chunks that declare large sizes -------------------------------------------------------

@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_a_chunk_declaring_more_than_the_chunk_budget_is_not_decompressed(tmp_path,
                                                                           compression):
    n = 256 * MIB
    bomb = mb.chunk(b"", compression, declared=n, crc=mb.zeros_crc(n),
                    data=mb.zeros_frame(n if compression == "zstd" else MIB, compression))
    path = write(tmp_path, "chunk.mcap", intact_chunk() + bomb + intact_chunk())
    offset = len(mb.MAGIC + mb.header() + intact_chunk())
    code, out, err = replay(path, "--summary")
    assert_over_budget(path, code, err, f"chunk at byte {offset} declares {n} uncompressed "
                                        "bytes, over the 64 MiB chunk budget")
    assert "messages  2" in out  # the chunks on both sides were read


def _big_message_chunk(n: int, compression: str = "zstd") -> bytes:
    """A chunk (CRC right) of one message whose data is zeros, ``n`` bytes uncompressed."""
    prefix = b"\x05" + struct.pack("<QHIQQ", n - 9, 1, 0, 1, 1)
    return mb.chunk(b"", compression, declared=n, crc=mb.zeros_crc(n, prefix),
                    data=mb.zeros_frame(n, compression, prefix), start=1, end=1)


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_chunks_with_valid_crcs_stop_at_the_total_budget(tmp_path, compression):
    """Chunks of 60 MiB (under the chunk budget) whose CRCs check: the 256 MiB total stops
    the read after four; the messages they hold are over the message budget. (lz4 packs
    zeros 255 to 1 at best: that file is 1.4 MB.)"""
    one = _big_message_chunk(60 * MIB, compression)
    n = 16 if compression == "zstd" else 6
    path = write(tmp_path, "chunks.mcap", METRICS_CHUNK() + one * n,
                 limit=1_000_000 if compression == "zstd" else 2_500_000)
    code, out, err = replay(path, "--summary", "--json")
    assert_over_budget(path, code, err, "16 MiB message budget")
    problems = json.loads(out)["problems"]
    spent = [p for p in problems if "total decompressed-bytes budget" in p["what"]]
    assert spent and spent[0]["end"] == path.stat().st_size
    assert len([p for p in problems if "message budget" in p["what"]]) == 4


def METRICS_CHUNK() -> bytes:  # noqa: N802 - reads as the constant it stands for
    return mb.chunk(METRICS, start=0, end=0)


def test_chunks_of_messages_under_the_budgets_stop_at_the_total(tmp_path):
    """15-MiB messages are within every per-record budget: the total bounds what is kept."""
    one = _big_message_chunk(15 * MIB)
    path = write(tmp_path, "kept.mcap", METRICS_CHUNK() + one * 20)
    code, out, err = replay(path, "--summary")
    assert_over_budget(path, code, err, "reading stopped at byte",
                       "256 MiB decompressed or parsed")
    assert "messages  17" in out  # 17 chunks of 15 MiB fit in 256 MiB


def test_a_chunk_that_decompresses_to_more_than_it_declares_is_read_no_further(tmp_path):
    lie = mb.chunk(b"", declared=MIB, crc=0, data=mb.zeros_frame(200 * MIB))
    path = write(tmp_path, "lie.mcap", intact_chunk() + lie)
    code, out, err = replay(path, "--summary")
    assert code == 0, err
    assert "decompresses to 1048577+ bytes, its header says 1048576" in out


# --- chunks that fail their CRC ------------------------------------------------------------

def test_chunks_failing_their_crc_count_against_the_total(tmp_path):
    n = 60 * MIB
    bad = mb.chunk(b"", declared=n, crc=1, data=mb.zeros_frame(n))
    path = write(tmp_path, "crc.mcap", intact_chunk() + bad * 20)
    code, out, err = replay(path, "--summary")
    assert_over_budget(path, code, err, "total decompressed-bytes budget")
    assert "messages  1" in out and out.count("CRC mismatch") >= 1


# --- resyncing -----------------------------------------------------------------------------

def test_chunk_headers_hidden_in_skippable_frames_cost_at_most_the_total(tmp_path):
    """Damage makes the reader resync; every hidden chunk header it tries is a decompression
    (60 MiB each, counted) or is refused unread (256 MiB, over the chunk budget)."""
    hidden = mb.chunk(b"", declared=60 * MIB, crc=0, data=mb.zeros_frame(60 * MIB)) * 16
    hidden += mb.chunk(b"", declared=256 * MIB, crc=0, data=b"\x28\xb5\x2f\xfd") * 200
    outer = mb.chunk(b"", declared=1, data=mb.skippable_frame(hidden))
    path = write(tmp_path, "hidden.mcap", intact_chunk() + b"\xff" * 3 + outer)
    code, out, err = replay(path, "--summary")
    assert_over_budget(path, code, err, "total decompressed-bytes budget")
    assert "messages  1" in out


def test_resyncing_tries_a_bounded_number_of_places(tmp_path, monkeypatch):
    candidates = (b"\x0c" + bytes(8)) * 2000  # each looks like a record start, none parses
    path = write(tmp_path, "resync.mcap", intact_chunk() + b"\xff" + candidates)
    monkeypatch.setattr(budgets, "LOG_RESYNC_TRIES", 500)
    run_log = read_run(path, warn=False)
    assert "more than 500 places tried while resyncing" in run_log.over_budget
    assert run_log.n_messages == 1


def test_the_default_resync_budget_ends_within_the_time_budget(tmp_path):
    candidates = (b"\x0c" + bytes(8)) * 110_000  # 990 KB: more places than the budget
    path = tmp_path / "resync.mcap"
    path.write_bytes(mb.finish(intact_chunk() + b"\xff" + candidates))
    code, out, err = replay(path, "--summary")
    assert_over_budget(path, code, err, f"more than {budgets.LOG_RESYNC_TRIES} places")


# --- counts --------------------------------------------------------------------------------

def test_a_chunk_of_tiny_messages_stops_at_the_message_budget(tmp_path):
    tiny = mb.message(1, 1, b"{}")
    n = budgets.LOG_MESSAGES + 10
    records = METRICS + tiny * n
    path = write(tmp_path, "many.mcap", mb.chunk(records, start=1, end=1))
    code, out, err = replay(path, "--summary")
    assert_over_budget(path, code, err, f"more than {budgets.LOG_MESSAGES} messages")


def test_top_level_records_stop_at_the_record_budget(tmp_path, monkeypatch):
    metadata = mb.record(0x0C, mb.string("m") + struct.pack("<I", 0))
    path = write(tmp_path, "records.mcap", intact_chunk() + metadata * 300)
    monkeypatch.setattr(budgets, "LOG_RECORDS", 100)
    run_log = read_run(path, warn=False)
    assert "more than 100 records, over the record budget" in run_log.over_budget
    assert run_log.n_messages == 1


def test_a_message_nested_deeper_than_the_json_budget_is_refused(tmp_path):
    deep = b"[" * 100_000 + b"]" * 100_000
    path = write(tmp_path, "deep.mcap",
                 mb.chunk(METRICS + mb.message(1, 1, b'{"x": ' + deep + b"}"), start=1, end=1))
    code, out, err = replay(path, "--summary")
    assert_over_budget(path, code, err, "JSON nests more than 64 levels deep")
    assert "messages  1" in out


def test_an_undecodable_metrics_message_leaves_the_rest_of_the_summary(tmp_path):
    path = write(tmp_path, "metrics.mcap",
                 mb.chunk(METRICS + mb.message(1, 1, b"{not json"), start=1, end=1))
    code, out, err = replay(path, "--summary")
    assert code == 0, err
    assert "messages  1" in out and "/metrics message cannot be decoded" in out


@pytest.mark.parametrize("flag", ["--check", "--plot"])
def test_check_and_plot_of_a_file_over_a_budget_exit_2(tmp_path, flag):
    bomb = mb.chunk(b"", declared=256 * MIB, crc=0, data=mb.zeros_frame(MIB))
    path = write(tmp_path, "chunk.mcap", intact_chunk() + bomb)
    args = [flag] if flag == "--check" else [flag, str(tmp_path / "plots")]
    code, out, err = replay(path, *args)
    assert_over_budget(path, code, err, "64 MiB chunk budget")
    assert not (tmp_path / "plots").exists()


# --- npz and JSON loaders ------------------------------------------------------------------

def _npy_header(shape: tuple, dtype: str = "<f8") -> bytes:
    import io

    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": dtype, "fortran_order": False,
                                               "shape": shape})
    return buf.getvalue()


def _zip(path: Path, members: dict[str, bytes], declared: dict[str, int] | None = None) -> Path:
    """An archive of ``members`` (deflated); ``declared`` patches a member's stated size."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    raw = bytearray(path.read_bytes())
    for name, size in (declared or {}).items():
        encoded = name.encode()
        for sig, field in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):
            at = raw.find(sig)
            while at >= 0:
                name_at = at + (30 if sig == b"PK\x03\x04" else 46)
                if raw[name_at:name_at + len(encoded)] == encoded:
                    struct.pack_into("<I", raw, at + field, size)
                at = raw.find(sig, at + 4)
    path.write_bytes(bytes(raw))
    return path


def _artifact(tmp: Path, npz: Path, arrays: dict) -> Path:
    doc = json.loads((tmp / "src.json").read_text()) if (tmp / "src.json").exists() else {
        "format": "emds_lab.artifact", "version": 1, "kind": "stable_linear_ds",
        "params": {"dim": 2}}
    doc.update({"arrays": arrays, "npz": npz.name})
    path = npz.with_suffix(".json")
    path.write_text(json.dumps(doc))
    return path


def rollout(artifact: Path, tmp: Path) -> tuple[int, str]:
    code, _, err, seconds, peak = _run(
        ["-m", "emds_lab.cli.main", "task=rollout", "od=learned", f"od.path={artifact}",
         "task.plot=false", f"hydra.run.dir={tmp / 'run'}"], LOADER_SECONDS,
        f"rollout {artifact.parent.name}/{artifact.name}")
    assert "Traceback" not in err, err[-2000:]
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1, err[-2000:]
    return code, lines[0]


def test_an_artifact_nested_100000_deep_is_refused_before_parsing(tmp_path):
    path = tmp_path / "deep.json"
    path.write_text('{"format": "emds_lab.artifact", "x": ' + "[" * 100_000 + "]" * 100_000
                    + "}")
    _, line = rollout(path, tmp_path)
    assert f"{path}: JSON nests more than 64 levels deep" in line and "budget" in line


def test_an_artifact_json_over_the_size_budget_is_refused_from_its_size(tmp_path):
    path = tmp_path / "big.json"
    with path.open("wb") as fh:  # sparse: nothing is written but the size
        fh.truncate(budgets.JSON_BYTES + 1)
    _, line = rollout(path, tmp_path)
    assert f"{budgets.JSON_BYTES + 1} bytes, over the 64 MiB JSON file budget" in line


def test_an_npz_header_declaring_1e12_elements_is_refused_unread(tmp_path):
    npz = _zip(tmp_path / "od.npz", {"A.npy": _npy_header((10**12,)) + bytes(64)})
    path = _artifact(tmp_path, npz, {"A": {"shape": [10**12], "dtype": "<f8"}})
    _, line = rollout(path, tmp_path)
    assert "array 'A' declares shape (1000000000000,)" in line
    assert "over the 256 MiB array budget" in line


def test_an_npz_bomb_is_refused_from_its_headers(tmp_path):
    """A member that inflates to 2 GiB of zeros (its .npy header says so) in a 2-MB file."""
    n = 2**31 - 2**20
    header = _npy_header((n // 8,))
    npz = _zip(tmp_path / "od.npz", {"A.npy": header + bytes(8 * MIB)},
               declared={"A.npy": len(header) + n})
    assert npz.stat().st_size < 2_000_000
    path = _artifact(tmp_path, npz, {"A": {"shape": [n // 8], "dtype": "<f8"}})
    _, line = rollout(path, tmp_path)
    assert "over the 256 MiB array budget" in line


def test_an_npz_member_whose_header_disagrees_with_its_size_is_refused(tmp_path):
    header = _npy_header((1000,))
    npz = _zip(tmp_path / "od.npz", {"A.npy": header + bytes(8 * 10)})
    path = _artifact(tmp_path, npz, {"A": {"shape": [1000], "dtype": "<f8"}})
    _, line = rollout(path, tmp_path)
    assert "declares shape (1000,) of float64 (8000 bytes), its member holds 80 bytes" in line


def test_arrays_the_artifact_does_not_list_are_not_read(tmp_path):
    """An unlisted member declaring 2 GiB is never opened: the artifact loads at once."""
    from emds_lab.learning import StableLinearDS, save_model

    model = StableLinearDS().fit(np.array([[1.0, 0.0], [0.0, 1.0], [0.5, 0.5]]),
                                 -np.array([[1.0, 0.0], [0.0, 1.0], [0.5, 0.5]]))
    saved = save_model(tmp_path / "od", model)
    members = dict(np.load(saved.with_suffix(".npz")))
    header = _npy_header((2**28,))
    raw = {f"{k}.npy": _npy_bytes(v) for k, v in members.items()}
    raw["junk.npy"] = header + bytes(8 * MIB)
    _zip(saved.with_suffix(".npz"), raw, declared={"junk.npy": len(header) + 2**31})
    start = time.monotonic()
    kind, _, arrays = load_artifact(saved)
    assert time.monotonic() - start < 1 and "junk" not in arrays and kind
    with pytest.raises(DataError, match="over the 256 MiB array budget"):
        read_npz(saved.with_suffix(".npz"))


def _npy_bytes(arr: np.ndarray) -> bytes:
    import io

    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=False)
    return buf.getvalue()


def test_demonstration_and_sample_loaders_refuse_npz_bombs(tmp_path):
    header = _npy_header((2**27,))
    for name, load in (("demos.npz", load_demonstrations),
                       ("samples.npz", load_activation_samples)):
        path = _zip(tmp_path / name, {"t.npy": header + bytes(MIB), "s.npy": header,
                                      "pos.npy": header, "h.npy": header},
                    declared={"t.npy": len(header) + 2**30, "s.npy": len(header) + 2**30})
        with pytest.raises(DataError, match=r"over the 256 MiB array budget|member holds"):
            load(path)


def test_an_object_array_is_refused_without_unpickling(tmp_path):
    npz = tmp_path / "obj.npz"
    np.savez(npz, a=np.array([{"x": 1}], dtype=object))
    with pytest.raises(DataError, match="needs pickle"):
        read_npz(npz)


def test_the_shipped_arrays_read_as_numpy_reads_them():
    for path in sorted((REPO / "emds_lab" / "data").glob("*.npz")):
        ours = read_npz(path)
        with np.load(path, allow_pickle=False) as theirs:
            assert sorted(ours) == sorted(theirs.files)
            for name in ours:
                assert ours[name].dtype == theirs[name].dtype
                assert ours[name].shape == theirs[name].shape
                assert ours[name].tobytes() == theirs[name].tobytes()
