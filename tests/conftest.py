import os
import subprocess
import sys
from pathlib import Path

from emds_lab.numerics import pin

# The tests run the programs as `python -m emds_lab.cli.main` etc., which inherit this pin
# (the console scripts make it themselves, emds_lab.cli.entry); it also acts in this process
# when numpy is not loaded yet.
pin()

import pytest  # noqa: E402

import emds_lab.experiments  # noqa: E402, F401  (registers the experiments' config schemas)

os.environ.setdefault("MPLBACKEND", "Agg")
# Small matrices everywhere: BLAS threads only contend on a 2-core machine (10-20x slower).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
REPO = Path(__file__).resolve().parents[1]


def run_cli(module: str, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run an emds_lab console entry point in a subprocess (as a user would)."""
    env = {**os.environ, "MPLBACKEND": "Agg", "HYDRA_FULL_ERROR": "0"}
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=REPO)


@pytest.fixture
def cli():
    return run_cli


@pytest.fixture(scope="session")
def fig1a_run(tmp_path_factory):
    """A real fig1a run directory (run.mcap made by emds-lab itself)."""
    d = tmp_path_factory.mktemp("fig1a") / "run"
    proc = run_cli("emds_lab.cli", "task=fig1a", "task.plot=false", f"hydra.run.dir={d}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    return d
