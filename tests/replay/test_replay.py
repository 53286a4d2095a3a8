"""emds-lab-replay on real runs: summary, plot from the log alone, deterministic --check,
salvage of a truncated log, and refusal of foreign targets."""

import json

import pytest

from emds_lab.log import read_run


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    from tests.conftest import run_cli

    d = tmp_path_factory.mktemp("replay") / "fig1b"
    proc = run_cli("emds_lab.cli", "task=fig1b", f"hydra.run.dir={d}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    return d


def test_check_reruns_to_zero_difference(cli, run_dir):
    proc = cli("emds_lab.cli.replay", str(run_dir), "--check", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["check"]["max_abs_diff"] == 0.0
    assert out["check"]["rows_compared"] == 1001


def test_plot_redraws_even_when_the_run_drew_nothing(cli, fig1a_run, tmp_path):
    assert not list(fig1a_run.glob("*.png"))
    proc = cli("emds_lab.cli.replay", str(fig1a_run), "--plot", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "out" / "fig1a.png").stat().st_size > 10_000


def test_plot_redraws_from_the_log(cli, run_dir, tmp_path):
    proc = cli("emds_lab.cli.replay", str(run_dir / "run.mcap"), "--plot", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "fig1b.png").stat().st_size > 10_000


def test_truncated_log_is_salvaged_and_checked(cli, run_dir, tmp_path):
    data = (run_dir / "run.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    log = read_run(cut)
    assert log.salvaged and 0 < log.n_messages
    proc = cli("emds_lab.cli.replay", str(cut), "--summary", "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["salvaged"] is True


@pytest.mark.slow
def test_check_of_a_cut_log_says_its_rows_are_reproduced(cli, run_dir, tmp_path):
    """A killed run's log holds fewer rows and no metrics: no match, but every row it
    holds is reproduced, and the report says so instead of a bare row count."""
    data = (run_dir / "run.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    proc = cli("emds_lab.cli.replay", str(cut), "--check", "--json")
    assert proc.returncode == 1, proc.stderr
    check = json.loads(proc.stdout)["check"]
    assert check["ok"] is False and check["prefix_ok"] is True
    assert 0 < check["rows_logged"] == check["rows_compared"] < check["rows_rerun"] == 1001
    assert check["max_abs_diff"] == 0.0 and check["metrics_compared"] == 0
    assert "ends early" in check["first_difference"]["what"]
    text = cli("emds_lab.cli.replay", str(cut), "--check")
    assert text.returncode == 1 and "every logged row reproduced" in text.stdout
    whole = json.loads(cli("emds_lab.cli.replay", str(run_dir), "--check", "--json").stdout)
    assert whole["check"]["ok"] is True and whole["check"]["prefix_ok"] is False


def test_non_mcap_file_gives_a_clear_error(cli, tmp_path):
    bad = tmp_path / "notes.mcap"
    bad.write_text("just text")
    proc = cli("emds_lab.cli.replay", str(bad))
    assert proc.returncode == 2
    assert "notes.mcap" in proc.stderr and "Traceback" not in proc.stderr


def test_check_refuses_foreign_targets(tmp_path, run_dir):
    from emds_lab.replay import check_run
    from emds_lab.tasks.errors import ConfigError

    log = read_run(run_dir)
    log.metadata["config"]["yaml"] = log.metadata["config"]["yaml"].replace(
        "emds_lab.signals.profiles.SmoothStepSignal", "os.system")
    with pytest.raises(ConfigError, match="os.system"):
        check_run(log)
