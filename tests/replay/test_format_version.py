"""Every log records its format version; emds-lab-replay reruns and redraws only its own."""

from __future__ import annotations

import json

import pytest

from emds_lab.cli.replay import main
from emds_lab.log import FORMAT_VERSION, read_run
from tests.log.hostile import read_all, rewrite


def test_a_run_records_the_format_version(fig1a_run):
    assert FORMAT_VERSION == 1
    assert read_run(fig1a_run).metadata["run"]["format_version"] == "1"


@pytest.mark.parametrize("version, shown", [("0", "0"), ("2", "2"), (None, "0"),
                                            ("one", "'one'")])
@pytest.mark.parametrize("mode", ["--check", "--plot"])
def test_another_version_is_refused_in_one_line(version, shown, mode, fig1a_run, tmp_path,
                                                capsys):
    run = dict(read_all(fig1a_run / "run.mcap")[0]["run"])
    if version is None:
        run.pop("format_version")
    else:
        run["format_version"] = version
    log = rewrite(fig1a_run / "run.mcap", tmp_path / "run.mcap", metadata={"run": run})
    args = [str(log), mode] + ([str(tmp_path / "out")] if mode == "--plot" else [])
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err == (f"emds-lab-replay: error: {log}: log format version {shown}, this "
                   f"emds_lab reads version {FORMAT_VERSION}\n")
    assert not (tmp_path / "out").exists()


def test_the_summary_of_another_version_still_lists_its_topics(fig1a_run, tmp_path, capsys):
    run = {**read_all(fig1a_run / "run.mcap")[0]["run"], "format_version": "0"}
    log = rewrite(fig1a_run / "run.mcap", tmp_path / "run.mcap", metadata={"run": run})
    assert main([str(log), "--summary", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["topics"]["/loop/state"]["count"] > 100
