"""``emds-lab-replay --check`` compares everything a log records with a rerun's log.

Every tampered log is a real run's log rewritten with mcap's Writer (:mod:`tests.log.hostile`);
``--check`` must exit 1 (the log differs) or 2 (it cannot be compared) and say why; an intact
log, a live-view run's log and a search_grasp log pass.
"""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path

import pytest

from emds_lab.cli.replay import main
from emds_lab.log import RunLog, read_run
from emds_lab.log import foxglove as fx
from tests.conftest import run_cli
from tests.log.hostile import read_all, rewrite


def _check(log: Path, capsys, *extra: str) -> tuple[int, dict | None, str]:
    """Exit code, the JSON verdict (None if there is none) and stderr of ``--check``."""
    code = main([str(log), "--check", "--json", *extra])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return code, (json.loads(out)["check"] if out.strip() else None), err


def _differs(log: Path, capsys) -> dict:
    """The first difference of a log that must fail with exit 1."""
    code, result, err = _check(log, capsys)
    assert code == 1, err
    assert result["ok"] is False and result["differences"] >= 1
    return result["first_difference"]


def test_an_intact_log_passes_and_lists_what_it_did_not_compare(fig1a_run, capsys):
    code, result, err = _check(fig1a_run, capsys)
    assert code == 0, err
    assert result["ok"] and result["first_difference"] is None and result["differences"] == 0
    assert set(result["topics_compared"]) == set(read_run(fig1a_run).topics())
    assert result["messages_compared"] == read_run(fig1a_run).n_messages
    assert {"seed", "task", "emds_lab_version", "format_version"} <= set(
        result["run_keys_compared"])
    assert {"metadata run.git_commit", "metadata run.numerics"} <= set(result["excepted"])
    main([str(fig1a_run), "--check"])
    assert "excepted (not compared)" in capsys.readouterr().out


def _edit_metrics(change):
    def edit(topic, t, message):
        return change(message) if topic == "/metrics" else message
    return edit


def _renamed(message: dict) -> dict:
    message["converged_now"] = message.pop("converged")
    return message


@pytest.mark.parametrize("case, change, field, what", [
    ("emptied", lambda m: {}, "final_distance", "field only in the rerun"),
    ("dropped", lambda m: {k: v for k, v in m.items() if k != "path_length"}, "path_length",
     "field only in the rerun"),
    ("renamed", _renamed, "converged_now", "field only in the log"),
    ("added", lambda m: {**m, "bonus": 1.0}, "bonus", "field only in the log"),
])
def test_tampered_metrics_differ(case, change, field, what, fig1a_run, tmp_path, capsys):
    log = rewrite(fig1a_run / "run.mcap", tmp_path / f"{case}.mcap", edit=_edit_metrics(change))
    first = _differs(log, capsys)
    assert (first["topic"], first["field"]) == ("/metrics", field)
    assert what in first["what"]


def _edit_state_at(t0: float, change):
    def edit(topic, t, message):
        if topic == "/loop/state" and abs(t - t0) < 1e-9:
            change(message)
        return message
    return edit


@pytest.mark.parametrize("change, field, what", [
    (lambda m: m.pop("xdot"), "xdot", "field only in the rerun"),
    (lambda m: m.update(extra={"bogus": 1.0}), "extra", "field only in the log"),
    (lambda m: m.update(x=m["x"][:1]), "x", "1 numbers in the log, 2 in the rerun"),
    (lambda m: m.update(h="high"), "h", "a str in the log"),
])
def test_a_missing_or_extra_state_field_differs(change, field, what, fig1a_run, tmp_path,
                                                capsys):
    log = rewrite(fig1a_run / "run.mcap", tmp_path / "state.mcap",
                  edit=_edit_state_at(1.0, change))
    first = _differs(log, capsys)
    assert (first["topic"], first["field"], first["t"]) == ("/loop/state", field, 1.0)
    assert what in first["what"]


def _tf_moved(topic, t, data):
    if topic != "/tf" or abs(t - 2.0) > 1e-9:
        return data
    from emds_lab.log.protobuf import ProtobufDecoder

    schema = fx.frame_transforms([]).get_schema()
    plain = ProtobufDecoder().decode(schema.name, schema.data, data)
    moved = [fx.frame_transform(t, f["parent_frame_id"], f["child_frame_id"],
                                [f["translation"]["x"] + 0.01, f["translation"]["y"],
                                 f["translation"]["z"]], [f["rotation"][k] for k in "xyzw"])
             for f in plain["transforms"]]
    return fx.frame_transforms(moved).encode()


def _scene_emptied(topic, t, data):
    return fx.scene_update([]).encode() if topic == "/scene" and abs(t - 2.0) < 1e-9 else data


def test_an_altered_transform_differs(fig1a_run, tmp_path, capsys):
    log = rewrite(fig1a_run / "run.mcap", tmp_path / "tf.mcap", edit_raw=_tf_moved)
    first = _differs(log, capsys)
    assert (first["topic"], first["t"]) == ("/tf", 2.0)
    assert first["field"].startswith("transforms[0].translation.x")


def test_an_altered_scene_differs(fig1a_run, tmp_path, capsys):
    log = rewrite(fig1a_run / "run.mcap", tmp_path / "scene.mcap", edit_raw=_scene_emptied)
    first = _differs(log, capsys)
    assert (first["topic"], first["t"]) == ("/scene", 2.0)
    assert first["field"].startswith("entities")


def test_a_dropped_scene_message_differs(fig1a_run, tmp_path, capsys):
    log = rewrite(fig1a_run / "run.mcap", tmp_path / "scene.mcap",
                  edit_raw=lambda topic, t, d: None if topic == "/scene" and t > 3.0 else d)
    first = _differs(log, capsys)
    assert (first["topic"], first["field"]) == ("/scene", "rows")


def test_an_extra_topic_differs(fig1a_run, tmp_path, capsys):
    log = rewrite(fig1a_run / "run.mcap", tmp_path / "topic.mcap",
                  extra_messages=[("/metrics_copy", "/metrics", 4 * 10**9, b'{"a": 1}')])
    first = _differs(log, capsys)
    assert (first["topic"], first["what"]) == ("/metrics_copy", "topic only in the log")


@pytest.mark.parametrize("key, value", [("task", "fig1b"), ("seed", "1"),
                                        ("emds_lab_version", "0.0.1")])
def test_a_run_record_naming_another_task_seed_or_version_differs(key, value, fig1a_run,
                                                                  tmp_path, capsys):
    run = {**read_all(fig1a_run / "run.mcap")[0]["run"], key: value}
    log = rewrite(fig1a_run / "run.mcap", tmp_path / "run.mcap", metadata={"run": run})
    first = _differs(log, capsys)
    assert (first["field"], first["logged"]) == (f"run.{key}", value)


def test_an_extra_metadata_record_differs(fig1a_run, tmp_path, capsys):
    log = rewrite(fig1a_run / "run.mcap", tmp_path / "meta.mcap",
                  metadata={"versions": {"emds_lab": "0.1.0"}})
    assert _differs(log, capsys)["field"] == "metadata"


def test_a_second_config_record_is_refused(fig1a_run, tmp_path, capsys):
    other = read_all(fig1a_run / "run.mcap")[0]["config"]["yaml"].replace("A: 10.0", "A: 5.0")
    log = rewrite(fig1a_run / "run.mcap", tmp_path / "two.mcap",
                  extra_metadata=[("config", {"yaml": other})])
    for mode in (["--check"], ["--plot", str(tmp_path / "out")]):
        assert main([str(log), *mode]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "'config' appears more than once" in err, err


def test_a_log_without_its_log_level_cannot_be_compared(fig1a_run, tmp_path, capsys):
    run = dict(read_all(fig1a_run / "run.mcap")[0]["run"])
    run.pop("log_level")
    log = rewrite(fig1a_run / "run.mcap", tmp_path / "level.mcap", metadata={"run": run})
    code, result, err = _check(log, capsys)
    assert code == 2 and result is None
    assert "log_level" in err and err.count("\n") == 1


@pytest.fixture(scope="module")
def search_grasp_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("search_grasp") / "run"
    proc = run_cli("emds_lab.cli.main", "task=search_grasp", "task.duration=0.4",
                   "task.plot=false", f"hydra.run.dir={d}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    return d


def test_a_search_grasp_log_passes(search_grasp_run, capsys):
    code, result, err = _check(search_grasp_run, capsys)
    assert code == 0, err
    assert "/filter/timing update_s" in result["excepted"]
    assert "/metrics filter_time_s" in result["excepted"]


@pytest.mark.parametrize("key", ["grasped", "failure", "time_to_reach"])
def test_a_search_grasp_log_without_a_metric_differs(key, search_grasp_run, tmp_path, capsys):
    edit = _edit_metrics(lambda m: {k: v for k, v in m.items() if k != key})
    log = rewrite(search_grasp_run / "run.mcap", tmp_path / f"{key}.mcap", edit=edit)
    first = _differs(log, capsys)
    assert (first["topic"], first["field"], first["what"]) == (
        "/metrics", key, "message 0: field only in the rerun")


def test_a_live_view_run_passes(tmp_path, capsys):
    run = tmp_path / "live"
    proc = run_cli("emds_lab.cli.main", "task=fig1a", "task.duration=1.0", "log.live=true",
                   "log.live_port=0", f"hydra.run.dir={run}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    code, result, err = _check(run, capsys)
    assert code == 0, err
    assert result["rows_compared"] == result["rows_logged"] > 100


def test_a_failed_rerun_prints_one_line_and_keeps_its_traceback(fig1a_run, monkeypatch,
                                                                capsys):
    from emds_lab.tasks.rollout import RolloutTask

    def boom(*args, **kwargs):
        raise RuntimeError("the plant exploded")

    monkeypatch.setattr(RolloutTask, "execute", boom)
    monkeypatch.setattr(logging.root, "handlers", [])  # as on the command line
    code = main([str(fig1a_run), "--check"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert "the rerun failed (RuntimeError: the plant exploded)" in err
    error_file = Path(err.rsplit(" ", 1)[1].strip())
    assert error_file.name == "error.txt"
    try:
        assert "Traceback" in error_file.read_text()
        log = read_run(error_file.parent)
        assert any("the plant exploded" in m["message"] for _, m in log.messages("/log"))
    finally:
        shutil.rmtree(error_file.parent)


def test_a_cut_log_reports_its_salvage_note_once(fig1a_run, tmp_path, capsys):
    data = (fig1a_run / "run.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    note = read_run(cut, warn=False).salvage_note
    assert main([str(cut), "--check"]) == 1
    out, err = capsys.readouterr()
    assert (out + err).count(note) == 1 and "every logged row reproduced" in out


def _log_with_lines(path: Path, lines: list[tuple[str, str]]) -> RunLog:
    """A small log: the metadata records of a run and ``(logger name, text)`` lines."""
    from emds_lab.log import RunLogger

    with RunLogger(path) as log:
        log.add_metadata("run", {"task": "t", "seed": "0"})
        for i, (name, text) in enumerate(lines):
            log.write("/log", "foxglove.Log",
                      fx.log_message(0.1 * i, "INFO", text, name, str(path), 7), 0.1 * i)
    return read_run(path)


def test_log_lines_differ_by_their_text_not_by_paths_or_wall_clock_values(tmp_path):
    from emds_lab.replay import compare_logs

    a = _log_with_lines(tmp_path / "a.mcap", [
        ("emds_lab.x", "wrote /runs/one/fig.png"), ("emds_lab.x", "fit: {'fit_time_s': 1.5}"),
        ("emds_lab.log.writer", "waiting up to 5 s for Foxglove")])
    b = _log_with_lines(tmp_path / "b.mcap", [
        ("emds_lab.x", "wrote /tmp/two/fig.png"), ("emds_lab.x", "fit: {'fit_time_s': 2e-3}")])
    result = compare_logs(a, b)
    assert result["ok"], result["first_difference"]
    assert {"/log file", "/log lines of emds_lab.log.writer",
            "/log message: directories of absolute paths",
            "/log message: values of wall-clock keys"} <= set(result["excepted"])
    c = _log_with_lines(tmp_path / "c.mcap", [
        ("emds_lab.x", "wrote /tmp/two/other.png"), ("emds_lab.x", "fit: {'fit_time_s': 2}")])
    first = compare_logs(a, c)["first_difference"]
    assert (first["topic"], first["field"], first["t"]) == ("/log", "message", 0.0)
