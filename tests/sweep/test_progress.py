"""Sweep progress: how many trials a multirun has, counting outcomes, quiet without a TTY."""

import io
import time

import pytest

from emds_lab.sweep.progress import (
    SweepMonitor,
    TrialProgress,
    count_trials,
    interactive,
    scan,
)
from emds_lab.sweep.trial import write_status


@pytest.mark.parametrize("overrides,params,total", [
    (["seed=range(50)", "object=cylinder,cross,drill", "condition=emds,lmds"], None, 300),
    (["task=fig1a", "od.A=5,10,-1"], None, 3),
    (["seed=range(4)"], {"od.A": "1,2"}, 8),
    (["seed=0", "seed=1,2"], None, 2),  # the last value of a key wins, as in Hydra
    ([], None, 1),
])
def test_count_trials_as_the_basic_sweeper_splits_them(overrides, params, total):
    assert count_trials(overrides, params) == total


def test_unknown_sweep_syntax_gives_no_total():
    assert count_trials(["x=interval(0,1)"]) is None


class FakeTTY(io.StringIO):
    def isatty(self):
        return True


def test_bars_only_in_a_terminal_and_never_in_ci(monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    assert interactive(FakeTTY()) and not interactive(io.StringIO())
    monkeypatch.setenv("CI", "true")
    assert not interactive(FakeTTY())


def test_scan_counts_outcomes_of_this_launch_only(tmp_path):
    for i, status in enumerate(["completed", "failed", "skipped", "completed"]):
        (tmp_path / f"{i}_run").mkdir()
        write_status(tmp_path / f"{i}_run", status, [f"seed={i}"], error="boom" if
                     status == "failed" else None)
    counts = scan(tmp_path, since=0.0)
    assert (counts.completed, counts.failed, counts.skipped, counts.done) == (2, 1, 1, 4)
    assert counts.failed_dirs == [tmp_path / "1_run"]
    assert scan(tmp_path, since=time.time() + 10).done == 0  # an earlier launch's records
    assert scan(tmp_path / "missing", since=0.0).done == 0


def test_monitor_summary_counts_what_ended(tmp_path, caplog):
    monitor = SweepMonitor(tmp_path, total=2, show_bar=False).start()
    (tmp_path / "0_a").mkdir()
    write_status(tmp_path / "0_a", "failed", ["a=1"], error="ValueError: bad a")
    with caplog.at_level("INFO", logger="emds_lab.sweep.progress"):
        counts = monitor.stop()
    assert (counts.done, counts.failed) == (1, 1)
    assert "1 of 2 trials ended" in caplog.text and "ValueError: bad a" in caplog.text


def test_trial_bar_follows_plant_time_of_a_real_loop(monkeypatch):
    import numpy as np
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    from emds_lab.paths import CONF_DIR
    from emds_lab.tasks.loop import run_loop

    monkeypatch.delenv("CI", raising=False)
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["task=fig1a", "task.duration=0.5"])
    task = instantiate(cfg.task, _convert_="all")
    parts = task.build(cfg, np.random.default_rng(0))
    stream = FakeTTY()
    bar = TrialProgress(task.duration, stream=stream)
    assert bar.active and not TrialProgress(1.0, stream=io.StringIO()).active
    run_loop(parts, task.duration, task.initial_state(), hook=task, observers=[bar])
    assert not bar.active  # closed itself at the end
    assert "100%" in stream.getvalue() and "0.50/0.50 s plant time" in stream.getvalue()


def _single_run(tmp_path, stderr_tty: bool, ci: bool = False) -> str:
    """stderr of ``emds-lab task=fig1a`` (a single run), on a pseudo-terminal or a pipe."""
    import os
    import pty
    import subprocess
    import sys

    from tests.conftest import REPO

    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env.update({"MPLBACKEND": "Agg", "COLUMNS": "100", "LINES": "20"})
    if ci:
        env["CI"] = "true"
    args = [sys.executable, "-m", "emds_lab.cli.main", "task=fig1a",
            f"hydra.run.dir={tmp_path / ('tty' if stderr_tty else 'pipe')}"]
    if not stderr_tty:
        proc = subprocess.run(args, capture_output=True, text=True, env=env, cwd=REPO,
                              timeout=300)
        assert proc.returncode == 0, proc.stderr
        return proc.stderr
    leader, follower = pty.openpty()
    try:
        proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=follower, env=env,
                                cwd=REPO)
        os.close(follower)
        chunks = []
        while True:
            try:
                data = os.read(leader, 4096)
            except OSError:  # the terminal closed: the run ended
                break
            if not data:
                break
            chunks.append(data)
        assert proc.wait(timeout=300) == 0
    finally:
        os.close(leader)
    return b"".join(chunks).decode(errors="replace")


@pytest.mark.slow
def test_a_single_run_draws_its_bar_in_a_terminal_only(tmp_path):
    drawn = _single_run(tmp_path, stderr_tty=True)
    assert "4.00/4.00 s plant time" in drawn and "100%" in drawn, drawn[-500:]
    piped = _single_run(tmp_path, stderr_tty=False)
    assert "plant time" not in piped and "%|" not in piped, piped[-500:]
    in_ci = _single_run(tmp_path / "ci", stderr_tty=True, ci=True)
    assert "plant time" not in in_ci and "%|" not in in_ci, in_ci[-500:]
