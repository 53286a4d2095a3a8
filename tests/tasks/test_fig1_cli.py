"""The paper's Fig. 1 tasks end to end through the CLI, each with its characteristic metric."""

import json

import pytest

from emds_lab.log import FORMAT_VERSION, read_run


def run_task(cli, tmp_path, task, *overrides):
    run_dir = tmp_path / task
    proc = cli("emds_lab.cli", f"task={task}", f"hydra.run.dir={run_dir}", *overrides)
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads((run_dir / "metrics.json").read_text())
    return run_dir, metrics


@pytest.fixture(scope="module")
def fig1(tmp_path_factory):
    from tests.conftest import run_cli

    tmp = tmp_path_factory.mktemp("fig1")
    return {t: run_task(run_cli, tmp, t) for t in
            ["fig1a", "fig1b", "fig1c", "fig1c_release", "fig1d"]}


def test_fig1a_converges_faster_than_fig1b(fig1):
    (_, a), (_, b) = fig1["fig1a"], fig1["fig1b"]
    assert a["converged"] and b["converged"]
    assert a["time_to_converge"] < 0.6 * b["time_to_converge"]
    assert a["path_length"] < b["path_length"]


def test_fig1c_orbits_while_s_is_zero(fig1):
    _, c = fig1["fig1c"]
    assert not c["converged"]
    assert c["limit_cycle"]
    assert 0.3 < c["final_distance"] < 1.5  # neither converges nor diverges


def test_fig1c_release_converges_once_s_rises(fig1):
    _, c = fig1["fig1c_release"]
    assert c["converged"] and not c["limit_cycle"]
    assert c["time_to_converge"] > 3.0  # s only rises at t = 3 s


def test_fig1d_converges_and_every_run_writes_its_files(fig1):
    _, d = fig1["fig1d"]
    assert d["converged"]
    for task, (run_dir, _) in fig1.items():
        assert (run_dir / f"{task}.png").stat().st_size > 10_000
        log = read_run(run_dir)
        topics = log.topics()
        assert topics["/loop/state"]["count"] > 100
        assert {"/tf", "/scene", "/metrics"} <= set(topics)
        assert "yaml" in log.metadata["config"] and log.metadata["run"]["seed"] == "0"
        assert log.metadata["run"]["format_version"] == str(FORMAT_VERSION)
        # the floating-point code paths in effect (emds_lab.numerics) are on record
        numerics = json.loads(log.metadata["run"]["numerics"])
        assert {"openblas_core", "numpy_simd", "pinned"} <= set(numerics)


def test_command_line_override_changes_the_run(cli, tmp_path):
    _, slow = run_task(cli, tmp_path, "fig1a", "od.A=2.0", "task.duration=1.0")
    assert slow["duration"] == pytest.approx(1.0)
    assert not slow["converged"]
