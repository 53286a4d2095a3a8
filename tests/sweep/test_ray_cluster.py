"""A sweep on a real local Ray cluster: ``ray start --head`` on 127.0.0.1, then
``emds-lab -m hydra/launcher=ray_cluster hydra.launcher.ray.init.address=auto`` joins it;
results, resume, and the cluster stopped whatever happens.

Ray 2.61 requires token authentication for every cluster: the test makes a random token for
its own cluster (``RAY_AUTH_TOKEN``, shared by ``ray start``, the sweep and Ray's workers).
"""

import json
import os
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.cluster

pytest.importorskip("ray", reason="ray is not installed (pip install -e '.[test,ray]')")
pytest.importorskip("hydra_plugins.hydra_ray_launcher",
                    reason="hydra-ray-launcher is not installed (pip install -e '.[test,ray]')")

from tests.conftest import REPO, run_cli  # noqa: E402

SWEEP = ["task=fig1a", "seed=0,1,2", "task.duration=0.5", "task.plot=false",
         "hydra/launcher=ray_cluster", "hydra.launcher.ray.init.address=auto"]


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _ray(*args: str, env: dict, timeout: float) -> subprocess.CompletedProcess:
    ray = shutil.which("ray", path=str(Path(sys.executable).parent)) or "ray"
    return subprocess.run([ray, *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def ray_env():
    port = _free_port()
    temp_dir = tempfile.mkdtemp(prefix="ray")  # short: Ray's socket paths have a length limit
    env = {**os.environ, "PYTHONPATH": str(REPO), "RAY_AUTH_TOKEN": secrets.token_hex(32),
           "RAY_USAGE_STATS_ENABLED": "0", "MPLBACKEND": "Agg", "CI": "true"}
    try:
        started = _ray("start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}",
                       "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats",
                       f"--temp-dir={temp_dir}", env=env, timeout=180)
        assert started.returncode == 0, started.stdout[-2000:] + started.stderr[-2000:]
        yield env, port
    finally:
        _ray("stop", "--force", env=env, timeout=120)
        shutil.rmtree(temp_dir, ignore_errors=True)


def _sweep(env: dict, sweep_dir: Path) -> subprocess.CompletedProcess:
    old = dict(os.environ)
    os.environ.update(env)  # run_cli passes os.environ to the sweep
    try:
        return run_cli("emds_lab.cli", "-m", *SWEEP, f"hydra.sweep.dir={sweep_dir}",
                       timeout=400)
    finally:
        os.environ.clear()
        os.environ.update(old)


def test_a_sweep_joins_the_cluster_runs_and_resumes(ray_env, tmp_path):
    env, port = ray_env
    sweep_dir = tmp_path / "sweep"
    first = _sweep(env, sweep_dir)
    out = first.stdout + first.stderr
    assert first.returncode == 0, out[-3000:]
    # address=auto found the cluster this test started (its port; Ray names the node's IP)
    assert "Connected to Ray cluster" in out and "existing Ray cluster at address: " in out
    assert f":{port}..." in out
    assert "(_run_job pid=" in out  # the trials ran in Ray's worker processes
    runs = sorted(p for p in sweep_dir.iterdir() if p.is_dir())
    assert len(runs) == 3
    for run in runs:
        metrics = json.loads((run / "metrics.json").read_text())
        assert metrics["duration"] == pytest.approx(0.5)
        assert json.loads((run / ".trial.json").read_text())["status"] == "completed"
    markers = {r.name: (r / ".complete.json").read_bytes() for r in runs}

    second = _sweep(env, sweep_dir)
    assert second.returncode == 0, (second.stdout + second.stderr)[-3000:]
    for run in runs:
        assert json.loads((run / ".trial.json").read_text())["status"] == "skipped"
        assert (run / ".complete.json").read_bytes() == markers[run.name]
