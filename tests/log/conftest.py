import pytest


@pytest.fixture(scope="session")
def fig1a_run(tmp_path_factory):
    """A real fig1a run directory (run.mcap made by emds-lab itself)."""
    from tests.conftest import run_cli

    d = tmp_path_factory.mktemp("fig1a") / "run"
    proc = run_cli("emds_lab.cli.main", "task=fig1a", "task.plot=false", f"hydra.run.dir={d}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    return d
