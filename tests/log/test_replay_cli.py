"""emds-lab-replay on logs made here, run as a subprocess like a user would."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from emds_lab.cli.replay import main
from emds_lab.log import RunLogger

from .helpers import every_kind, loop_state


def _replay(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "emds_lab.cli.replay", *args],
                          capture_output=True, text=True, timeout=60)


def _make_run(run_dir: Path, n: int = 20) -> Path:
    with RunLogger(run_dir / "run.mcap", chunk_size=1024) as log:
        log.add_metadata("config", {"seed": "5"})
        for k in range(n):
            t = 0.05 * k
            for topic, name, message in every_kind(t):
                if topic != "/metrics":
                    log.write(topic, name, message, t)
        log.write("/metrics", "emds_lab.Metrics", {"success": False, "err": 1.0}, 0.5)
        log.write("/metrics", "emds_lab.Metrics",
                  {"success": True, "time_to_grasp": 0.95, "missed": None}, 0.05 * (n - 1))
    return run_dir


def test_summary_json_of_a_complete_run(tmp_path: Path) -> None:
    run_dir = _make_run(tmp_path / "run1")
    proc = _replay(str(run_dir), "--summary", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["salvaged"] is False and out["recovered_messages"] is None
    assert out["n_messages"] == 20 * 6 + 2
    assert out["topics"]["/loop_state"] == {"schema": "emds_lab.LoopState", "count": 20,
                                            "first_t": 0.0, "last_t": 0.95}
    assert out["topics"]["/metrics"]["count"] == 2
    assert out["metrics"] == {"success": True, "time_to_grasp": 0.95, "missed": None}
    assert abs(out["duration"] - 0.95) < 1e-9
    assert out["metadata_names"] == ["config"]


def test_default_action_is_a_text_summary(tmp_path: Path) -> None:
    run_dir = _make_run(tmp_path / "run1")
    proc = _replay(str(run_dir / "run.mcap"))
    assert proc.returncode == 0, proc.stderr
    assert "/loop_state" in proc.stdout and "emds_lab.LoopState" in proc.stdout
    assert "time_to_grasp" in proc.stdout and "0.95" in proc.stdout
    assert proc.stderr == ""


def test_salvaged_run_is_reported(tmp_path: Path) -> None:
    run_dir = _make_run(tmp_path / "run1", n=200)
    data = (run_dir / "run.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    proc = _replay(str(cut), "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["salvaged"] is True
    assert 0 < out["recovered_messages"] == out["n_messages"] < 200 * 6 + 2
    assert "salvaged" in proc.stderr and str(out["recovered_messages"]) in proc.stderr


def test_unreadable_logs_exit_2_with_a_message(tmp_path: Path) -> None:
    bad = tmp_path / "notes.mcap"
    bad.write_text("just text\n")
    proc = _replay(str(bad), "--json")
    assert proc.returncode == 2
    assert proc.stdout == "" and "not an MCAP file" in proc.stderr and str(bad) in proc.stderr
    assert "Traceback" not in proc.stderr
    assert main([str(tmp_path / "missing")]) == 2


def test_run_without_metrics(tmp_path: Path, capsys) -> None:
    with RunLogger(tmp_path / "run.mcap") as log:
        log.write("/loop_state", "emds_lab.LoopState", loop_state(0.0), 0.0)
    assert main([str(tmp_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["metrics"] is None and out["n_messages"] == 1
