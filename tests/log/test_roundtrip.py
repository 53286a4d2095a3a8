"""Write with RunLogger, read back with read_run: same messages, times, metadata."""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emds_lab.log import MCAPLogHandler, RunLogger, read_run
from emds_lab.log.encoding import decode_message, encode_message, to_jsonable

from .helpers import every_kind, load_schema, loop_state, plain


def test_every_message_kind_round_trips(tmp_path: Path) -> None:
    written: dict[str, list[tuple[float, dict]]] = {}
    with RunLogger(tmp_path / "run.mcap") as log:
        for k in range(5):
            t = 0.1 * k
            for topic, name, message in every_kind(t):
                log.write(topic, name, message, t)
                written.setdefault(topic, []).append((round(t * 1e9) / 1e9, plain(message)))
    run_log = read_run(tmp_path)  # a run directory
    assert not run_log.salvaged and run_log.salvage_note is None
    assert run_log.n_messages == 5 * len(every_kind(0.0))
    topics = run_log.topics()
    for topic, name, _ in every_kind(0.0):
        assert topics[topic] == {"schema": name, "count": 5, "first_t": 0.0, "last_t": 0.4}
        got = run_log.messages(topic)
        assert got == written[topic]
        for _, message in got:
            jsonschema.validate(message, load_schema(name))
    assert math.isclose(run_log.duration, 0.4)


def test_numpy_and_nan_are_encoded_as_plain_json(tmp_path: Path) -> None:
    msg = loop_state(0.0)
    msg["x"] = np.array([1.0, np.nan, np.inf])
    msg["extra"] = {"a": np.float32(np.nan), "b": np.int64(3), "c": np.bool_(True)}
    with RunLogger(tmp_path / "x.mcap") as log:
        log.write("/loop_state", "emds_lab.LoopState", msg, 0.0)
    (_, back), = read_run(tmp_path / "x.mcap").messages("/loop_state")
    assert back["x"] == [1.0, None, None]
    assert back["extra"] == {"a": None, "b": 3, "c": True}
    assert back["xdot_des"] == [1e-3, 2.5, -3.0] and back["h"] == 0.75


def test_times_are_the_run_clock_in_nanoseconds(tmp_path: Path) -> None:
    ts = [0.0, 1e-9, 0.123456789, 7.5, 3600.000000001]
    with RunLogger(tmp_path / "t.mcap") as log:
        for t in ts:
            log.write("/m", "emds_lab.Metrics", {"t": t}, t)
    from mcap.reader import make_reader

    with open(tmp_path / "t.mcap", "rb") as fh:
        ns = [(m.log_time, m.publish_time) for _, _, m in make_reader(fh).iter_messages()]
    assert ns == [(round(t * 1e9), round(t * 1e9)) for t in ts]
    assert [t for t, _ in read_run(tmp_path / "t.mcap").messages("/m")] == \
        [n / 1e9 for n, _ in ns]


def test_same_messages_give_identical_message_records(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    records = []
    for name in ("a", "b"):
        with RunLogger(tmp_path / f"{name}.mcap") as log:
            for k in range(50):
                log.write("/loop_state", "emds_lab.LoopState", loop_state(k * 0.01, k), k * 0.01)
        with open(tmp_path / f"{name}.mcap", "rb") as fh:
            records.append([(m.log_time, m.publish_time, m.sequence, m.data)
                            for _, _, m in make_reader(fh).iter_messages()])
    assert len(records[0]) == 50 and records[0] == records[1]
    first = records[0][0][2]
    assert [r[2] for r in records[0]] == list(range(first, first + 50))


def test_write_many_gives_the_records_of_one_write_each(tmp_path: Path) -> None:
    """The loop writes its state in groups: the file must be the one single writes give."""
    from mcap.reader import make_reader

    items = [(loop_state(k * 0.01, k), k * 0.01) for k in range(50)]
    records = {}
    for name in ("single", "many"):
        with RunLogger(tmp_path / f"{name}.mcap") as log:
            log.write("/scene", "emds_lab.Metrics", {"t": 0.0}, 0.0)
            if name == "single":
                for msg, t in items:
                    log.write("/loop_state", "emds_lab.LoopState", msg, t)
            else:
                log.write_many("/loop_state", "emds_lab.LoopState", items[:20])
                log.write_many("/loop_state", "emds_lab.LoopState", [])
                log.write_many("/loop_state", "emds_lab.LoopState", items[20:])
            assert log.n_messages == 51 and log.last_t == pytest.approx(0.49)
        with open(tmp_path / f"{name}.mcap", "rb") as fh:
            records[name] = [(c.topic, m.log_time, m.sequence, m.data)
                             for _, c, m in make_reader(fh).iter_messages()]
    assert len(records["single"]) == 51 and records["many"] == records["single"]


def test_write_many_stops_at_a_bad_time_and_keeps_what_came_before(tmp_path: Path) -> None:
    with RunLogger(tmp_path / "run.mcap") as log:
        good = [(loop_state(0.01 * k, k), 0.01 * k) for k in range(3)]
        with pytest.raises(ValueError, match="finite number of seconds"):
            log.write_many("/loop_state", "emds_lab.LoopState",
                           good + [(loop_state(1.0), math.nan), (loop_state(2.0), 2.0)])
        with pytest.raises(ValueError, match="registered with schema"):
            log.write_many("/loop_state", "emds_lab.Metrics", good)
    assert [t for t, _ in read_run(tmp_path / "run.mcap").messages("/loop_state")] == \
        [0.0, 0.01, 0.02]
    with pytest.raises(ValueError, match="is closed"):
        log.write_many("/loop_state", "emds_lab.LoopState", good)


def test_metadata_round_trips(tmp_path: Path) -> None:
    config = {"seed": "7", "task": "search_grasp", "yaml": "a: 1\nb: [2, 3]\n", "unicode": "µ"}
    with RunLogger(tmp_path / "run.mcap") as log:
        log.add_metadata("config", config)
        log.write("/m", "emds_lab.Metrics", {"x": 1}, 0.0)
        log.add_metadata("versions", {"emds_lab": "0.1.0"})
    run_log = read_run(tmp_path / "run.mcap")
    assert run_log.metadata == {"config": config, "versions": {"emds_lab": "0.1.0"}}


def test_metadata_must_be_strings(tmp_path: Path) -> None:
    with RunLogger(tmp_path / "run.mcap") as log:
        with pytest.raises(TypeError, match="'seed'"):
            log.add_metadata("config", {"seed": 7})


def test_write_errors_name_the_problem(tmp_path: Path) -> None:
    with RunLogger(tmp_path / "run.mcap") as log:
        with pytest.raises(ValueError, match="unknown Foxglove schema 'foxglove.Nope'"):
            log.write("/x", "foxglove.Nope", {}, 0.0)
        log.write("/x", "emds_lab.Metrics", {"a": 1}, 0.0)
        with pytest.raises(ValueError, match="topic '/x' was registered with schema"):
            log.write("/x", "foxglove.Log", {}, 0.0)
        with pytest.raises(ValueError, match=">= 0"):
            log.write("/x", "emds_lab.Metrics", {"a": 1}, -1.0)
        with pytest.raises(ValueError, match="unknown schema name 'emds_lab.Nope'"):
            log.write("/y", "emds_lab.Nope", {}, 0.0)
        with pytest.raises(TypeError, match="object"):
            log.write("/x", "emds_lab.Metrics", {"a": object()}, 0.0)
        with pytest.raises(TypeError, match="takes foxglove.Log messages.*got a dict"):
            log.write("/log", "foxglove.Log", {"message": "x"}, 0.0)
    with pytest.raises(ValueError, match="closed"):
        log.write("/x", "emds_lab.Metrics", {"a": 1}, 1.0)
    assert read_run(tmp_path).messages("/x") == [(0.0, {"a": 1})]


@pytest.mark.parametrize("level", [-1, 23, 1.5, True, "1"])
def test_a_bad_compression_level_is_named(tmp_path: Path, level) -> None:
    with pytest.raises(ValueError, match="compression_level must be an integer in 0..22"):
        RunLogger(tmp_path / "run.mcap", compression_level=level)
    assert not (tmp_path / "run.mcap").exists()


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_every_compression_level_reads_back_the_same(tmp_path: Path, compression) -> None:
    """Level 1 (the default), the compressor's own default (0) and a slow level give the
    same messages back."""
    got = {}
    for level in (0, 1, 19):
        path = tmp_path / f"{compression}_{level}.mcap"
        with RunLogger(path, compression=compression, compression_level=level) as log:
            for k in range(200):
                log.write("/loop_state", "emds_lab.LoopState", loop_state(k * 0.01, k),
                          k * 0.01)
        got[level] = read_run(path).messages("/loop_state")
    assert len(got[1]) == 200 and got[0] == got[1] == got[19]


def test_unknown_topic_names_the_topics_it_has(tmp_path: Path) -> None:
    with RunLogger(tmp_path / "run.mcap") as log:
        log.write("/metrics", "emds_lab.Metrics", {"a": 1}, 0.0)
    run_log = read_run(tmp_path)
    with pytest.raises(KeyError, match="/metrics"):
        run_log.messages("/nope")
    assert run_log.last_message("/nope") is None
    assert run_log.last_message("/metrics") == (0.0, {"a": 1})


def test_log_handler_forwards_records_at_run_time(tmp_path: Path) -> None:
    logger = logging.getLogger("emds_lab.test_log_handler")
    logger.setLevel(logging.DEBUG)
    logger.propagate = False
    with RunLogger(tmp_path / "run.mcap") as log:
        handler = MCAPLogHandler(log, level=logging.INFO)
        logger.addHandler(handler)
        try:
            log.write("/loop_state", "emds_lab.LoopState", loop_state(2.5), 2.5)
            logger.debug("not logged")
            logger.warning("contact lost at %d", 3)
        finally:
            logger.removeHandler(handler)
    (t, msg), = read_run(tmp_path).messages("/log")
    assert t == 2.5 and msg["timestamp"] == {"sec": 2, "nsec": 500_000_000}
    assert msg["level"] == 3 and msg["message"] == "contact lost at 3"
    assert msg["name"] == "emds_lab.test_log_handler" and msg["line"] > 0
    jsonschema.validate(msg, load_schema("foxglove.Log"))


_leaf = st.one_of(st.none(), st.booleans(), st.integers(-2**53, 2**53), st.text(max_size=8),
                  st.floats(allow_nan=True, allow_infinity=True))
_tree = st.recursive(_leaf, lambda c: st.lists(c, max_size=4)
                     | st.dictionaries(st.text(max_size=5), c, max_size=4), max_leaves=20)


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(st.text(max_size=5), _tree, max_size=5))
def test_encoding_is_strict_json_and_round_trips(message: dict) -> None:
    data = encode_message(message)
    def no_constants(token: str) -> None:
        raise AssertionError(f"non-standard JSON token {token} in {data!r}")

    decoded = json.loads(data, parse_constant=no_constants)
    assert decoded == decode_message(data)
    assert decoded == to_jsonable(message)
