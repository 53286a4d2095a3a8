"""Outputs stay inside their folders: names that become files are refused when they are
paths, from the command line (and so from a log, which the same validator checks)."""

import pytest

from emds_lab.learning.entry import _output
from emds_lab.tasks.errors import ConfigError
from emds_lab.tasks.schemas import data_path


@pytest.mark.parametrize("override, key", [
    ("task.name=../../x", "task.name"),
    ("task.name=a/b", "task.name"),
    ("task.learn.artifact=../../../x", "task.learn.artifact"),
])
def test_a_name_that_leaves_the_run_folder_is_a_config_error(cli, tmp_path, override, key):
    task = "task=learn_od" if "learn" in override else "task=fig1a"
    proc = cli("emds_lab.cli", task, override, f"hydra.run.dir={tmp_path / 'run'}")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and "not a path" in lines[0], proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr
    for folder in (tmp_path, tmp_path.parent, tmp_path.parent.parent):
        assert not list(folder.glob("x.*")), f"a file landed in {folder}"


@pytest.mark.parametrize("name", ["../x", "a/b", "..", "", "/abs"])
def test_the_learners_refuse_an_artifact_path(tmp_path, name):
    with pytest.raises(ValueError, match="file name"):
        _output(tmp_path, name)
    assert _output(tmp_path, "od") == tmp_path / "od"


def test_emds_data_stays_in_the_shipped_folder():
    with pytest.raises(ConfigError, match="a file shipped in"):
        data_path("../tasks/schemas.py")
    assert data_path("hs_samples_1d.npz").endswith("hs_samples_1d.npz")
