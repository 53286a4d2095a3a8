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

# The tiers: plain `pytest` runs the fast tier, every test not carrying one of these markers
# (registered in pyproject.toml); `pytest --all` runs everything, `pytest -m EXPR` what EXPR
# selects (e.g. `-m "slow or gui or cluster or bench"`: all but the fast tier).
TIERS = ("slow", "gui", "cluster", "bench")


def pytest_addoption(parser):
    parser.addoption("--all", action="store_true", default=False,
                     help=f"run every test, also those marked {', '.join(TIERS)} (deselected "
                          "unless --all or -m is given)")


def _fast_tier_only(config) -> bool:
    return not (config.getoption("--all") or config.option.markexpr)


def pytest_report_header(config):
    if _fast_tier_only(config):
        return (f"fast tier: tests marked {', '.join(TIERS)} are deselected "
                "(pytest --all runs them too)")
    return None


def pytest_collection_modifyitems(config, items):
    if not _fast_tier_only(config):
        return
    kept, deselected = [], []
    for item in items:
        tiered = any(item.get_closest_marker(name) for name in TIERS)
        (deselected if tiered else kept).append(item)
    if deselected:
        config.hook.pytest_deselected(items=deselected)
        items[:] = kept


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
    """A real fig1a run directory without figures (run.mcap made by emds-lab itself); shared,
    so a test must not change it."""
    d = tmp_path_factory.mktemp("fig1a") / "run"
    proc = run_cli("emds_lab.cli", "task=fig1a", "task.plot=false", f"hydra.run.dir={d}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    return d
