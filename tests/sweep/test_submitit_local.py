"""The SLURM code path (Hydra's submitit launcher) run locally with hydra/launcher=slurm_local.

Needs the ``slurm`` extra (``pip install -e '.[slurm]'``): hydra-submitit-launcher.
"""

import json

import pytest

from tests.conftest import run_cli

pytestmark = pytest.mark.cluster


def test_submitit_sweep_isolates_a_failure_and_resumes(tmp_path):
    sweep = tmp_path / "sweep"
    args = ["-m", "hydra/launcher=slurm_local", "task=fig1a", "od.A=5,-1", "task.duration=0.3",
            "task.plot=false", f"hydra.sweep.dir={sweep}"]
    first = run_cli("emds_lab.cli", *args)
    assert first.returncode == 1, first.stderr[-2000:]
    assert "Submitit 'local'" in first.stdout + first.stderr
    good, bad = sorted(p for p in sweep.iterdir() if p.is_dir() and p.name[0].isdigit())
    assert json.loads((good / "metrics.json").read_text())["duration"] > 0
    assert "positive definite" in (bad / "error.txt").read_text()
    assert (sweep / ".submitit").is_dir()  # the jobs ran through submitit
    second = run_cli("emds_lab.cli", *args)
    assert second.returncode == 1
    assert json.loads((good / ".trial.json").read_text())["status"] == "skipped"
    assert json.loads((bad / ".trial.json").read_text())["status"] == "failed"
