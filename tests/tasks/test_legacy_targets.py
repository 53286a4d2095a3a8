"""Logs written before the experiments left emds_lab.tasks still replay, bit for bit."""

import importlib
import json
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from emds_lab.log import read_run
from emds_lab.tasks.legacy_targets import LEGACY_TARGETS, upgrade_targets
from emds_lab.tasks.schemas import SCHEMAS

DATA = Path(__file__).parent / "data"


def test_every_old_name_is_gone_and_every_new_name_is_a_registered_component():
    for old, new in LEGACY_TARGETS.items():
        module, _, attr = old.rpartition(".")
        with pytest.raises(ModuleNotFoundError):
            importlib.import_module(module)
        assert new in SCHEMAS, new
        module, _, attr = new.rpartition(".")
        assert callable(getattr(importlib.import_module(module), attr))


def test_upgrade_renames_exact_names_only():
    cfg = OmegaConf.create({
        "task": {"_target_": "emds_lab.tasks.search_grasp.SearchGraspTask", "name": "x"},
        "items": [{"_target_": "emds_lab.tasks.obstacles.AvoidOverTask"}],
        "od": {"_target_": "emds_lab.tasks.components.linear_od"},
        "other": {"_target_": "emds_lab.tasks.search_grasp.SomethingElse"},
    })
    upgrade_targets(cfg)
    assert cfg.task._target_ == "emds_lab.experiments.exp1.search_grasp.SearchGraspTask"
    assert cfg.task.name == "x"
    assert cfg["items"][0]._target_ == "emds_lab.experiments.exp2.obstacles.AvoidOverTask"
    assert cfg.od._target_ == "emds_lab.tasks.components.linear_od"
    assert cfg.other._target_ == "emds_lab.tasks.search_grasp.SomethingElse"


@pytest.mark.parametrize("name", ["legacy_search_grasp", "legacy_avoid_over"])
def test_a_log_naming_the_old_targets_replays_identically(name, cli, tmp_path):
    log = DATA / f"{name}.mcap"
    stored = read_run(log).metadata["config"]["yaml"]
    assert "emds_lab.tasks.search_grasp" in stored or "emds_lab.tasks.obstacles" in stored
    proc = cli("emds_lab.cli.replay", "--check", "--json", "--plot", str(tmp_path), str(log))
    assert proc.returncode == 0, proc.stderr
    check = json.loads(proc.stdout)["check"]
    assert check["ok"] is True
    assert check["max_abs_diff"] == 0.0
    assert check["rows_compared"] == check["rows_logged"] == 41
    assert list(tmp_path.glob("*.png"))
