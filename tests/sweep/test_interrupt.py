"""Interrupting a real ``emds-lab -m`` sweep (joblib/loky, the default launcher; issue 10):
Ctrl-C, SIGTERM or SIGKILL of the sweep process stops its workers, leaves every trial
complete or marked interrupted with its run.mcap closed, prints no traceback, and leaves
no process behind for more than a few seconds."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from emds_lab.log import read_run
from tests.conftest import REPO

ORPHAN_S = 10.0  # "a few seconds": no process of the sweep may outlive its parent by more


def _group(pgid: int) -> list[int]:
    """Live (non-zombie) processes of a process group, from /proc."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if int(fields[2]) == pgid and fields[0] != "Z":
            found.append(int(entry.name))
    return found


def _started(sweep_dir: Path, n: int) -> bool:
    return len([p for p in sweep_dir.glob("*/run.mcap") if p.stat().st_size > 0]) >= n


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("how", ["ctrl_c", pytest.param("sigterm", marks=pytest.mark.slow),
                                 "sigkill"])
def test_interrupted_sweep_leaves_no_orphans_and_marks_its_trials(how, tmp_path):
    sweep_dir = tmp_path / "sweep"
    out, err = tmp_path / "stdout.txt", tmp_path / "stderr.txt"
    env = {**os.environ, "MPLBACKEND": "Agg", "HYDRA_FULL_ERROR": "0"}
    with out.open("w") as fo, err.open("w") as fe:
        proc = subprocess.Popen(
            [sys.executable, "-m", "emds_lab.cli", "-m", "seed=0,1,2", "task=fig1a",
             "task.duration=3000", "task.plot=false", "hydra.launcher.n_jobs=2",
             f"hydra.sweep.dir={sweep_dir}"],
            stdout=fo, stderr=fe, cwd=REPO, env=env, start_new_session=True)
    try:
        deadline = time.monotonic() + 180
        while not _started(sweep_dir, 2) and time.monotonic() < deadline:
            assert proc.poll() is None, err.read_text()[-2000:]
            time.sleep(0.2)
        assert _started(sweep_dir, 2), "the trials did not start"
        time.sleep(1.0)
        if how == "ctrl_c":
            os.killpg(proc.pid, signal.SIGINT)  # what a terminal sends to the whole job
        else:
            os.kill(proc.pid, signal.SIGTERM if how == "sigterm" else signal.SIGKILL)
        proc.wait(timeout=60)
        gone_by = time.monotonic() + ORPHAN_S
        while _group(proc.pid) and time.monotonic() < gone_by:
            time.sleep(0.1)
        assert not _group(proc.pid), f"processes outlived the sweep by {ORPHAN_S} s"
    finally:
        if _group(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    stderr = err.read_text()
    if how != "sigkill":
        assert proc.returncode == 130, stderr[-2000:]
        assert "Traceback" not in stderr and "interrupted" in stderr
        assert "hydra.sweep.dir=" in stderr  # how to resume
    trials = [p for p in sweep_dir.iterdir() if (p / ".hydra").is_dir()]
    assert len(trials) >= 2
    for trial in trials:
        if (trial / ".complete.json").exists():
            continue
        status = json.loads((trial / ".trial.json").read_text())
        assert status["status"] == "interrupted", (trial, status)
        if (trial / "run.mcap").exists():
            run_log = read_run(trial)
            assert not run_log.salvaged, f"{trial}: run.mcap was not closed"
            assert run_log.n_messages > 0


@pytest.mark.parametrize("signums, gap", [((signal.SIGINT,), 0), ((signal.SIGTERM,), 0),
                                          ((signal.SIGINT, signal.SIGINT), 0.05),
                                          ((signal.SIGINT, signal.SIGINT), 0.5)])
def test_interrupted_single_run_closes_its_log(signums, gap, tmp_path):
    """A single (non-sweep) run stopped by Ctrl-C or SIGTERM exits 130 with no traceback
    and leaves a closed, readable run.mcap (SIGTERM used to kill it the default way); so
    does a second Ctrl-C while it stops."""
    run_dir = tmp_path / "run"
    env = {**os.environ, "MPLBACKEND": "Agg", "HYDRA_FULL_ERROR": "0"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "emds_lab.cli", "task=fig1a", "task.duration=3000",
         "task.plot=false", f"hydra.run.dir={run_dir}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=REPO, env=env,
        # as from a terminal: a shell that starts the test suite in the background (CI
        # scripts) ignores SIGINT, and a child inherits that
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 120
        mcap = run_dir / "run.mcap"
        while not (mcap.exists() and mcap.stat().st_size > 0) and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read()[-2000:]
            time.sleep(0.2)
        time.sleep(1.0)
        for signum in signums:
            proc.send_signal(signum)
            time.sleep(gap)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, stderr[-2000:]
    assert "Traceback" not in stderr and "interrupted" in stderr
    run_log = read_run(run_dir)
    assert not run_log.salvaged, "run.mcap was not closed"
    assert run_log.n_messages > 0
