"""Resume and failure isolation of one trial (run_trial), in process, with real runs."""

import json

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import open_dict

from emds_lab.paths import CONF_DIR
from emds_lab.sweep import TrialFailed, config_hash, is_complete, run_trial
from emds_lab.sweep.trial import incomplete_reason
from emds_lab.tasks.runner import run_task

BASE = ["task=fig1a", "task.duration=0.3", "task.plot=false"]


def composed(*overrides):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=[*BASE, *overrides])


class CountingRun:
    """The real task runner, counting how often it actually runs."""

    def __init__(self):
        self.calls = 0

    def __call__(self, cfg, run_dir):
        self.calls += 1
        return run_task(cfg, run_dir).metrics


def test_complete_trial_is_skipped_and_a_changed_config_reruns(tmp_path):
    run = CountingRun()
    cfg = composed("od.A=5")
    first = run_trial(cfg, tmp_path, run, ["od.A=5"], "0")
    assert first.status == "completed" and run.calls == 1
    assert is_complete(tmp_path, config_hash(cfg))
    again = run_trial(composed("od.A=5"), tmp_path, run, ["od.A=5"], "0")
    assert again.status == "skipped" and run.calls == 1
    assert again.metrics == first.metrics == json.loads((tmp_path / "metrics.json").read_text())
    assert incomplete_reason(tmp_path, config_hash(composed("od.A=6"))) == \
        "the config changed since it completed"
    changed = run_trial(composed("od.A=6"), tmp_path, run, ["od.A=6"], "0")
    assert changed.status == "completed" and run.calls == 2


def test_rerun_flag_forces_a_run_and_does_not_change_the_hash(tmp_path):
    run = CountingRun()
    run_trial(composed("od.A=5"), tmp_path, run, [], "0")
    forced = composed("od.A=5", "++sweep.rerun=true")
    assert config_hash(forced) == config_hash(composed("od.A=5"))
    assert run_trial(forced, tmp_path, run, [], "0").status == "completed"
    assert run.calls == 2
    with pytest.raises(Exception, match="sweep.rerun"):  # the schema rejects a non-bool
        composed("od.A=5", "sweep.rerun=maybe")


def test_edited_or_missing_metrics_make_the_trial_incomplete(tmp_path):
    cfg = composed("od.A=5")
    run_trial(cfg, tmp_path, CountingRun(), [], "0")
    metrics = tmp_path / "metrics.json"
    edited = {**json.loads(metrics.read_text()), "duration": 99.0}
    metrics.write_text(json.dumps(edited))
    assert "metrics.json is missing or was changed" in incomplete_reason(tmp_path, config_hash(cfg))
    metrics.unlink()
    assert not is_complete(tmp_path, config_hash(cfg))


def test_failure_is_recorded_and_raised_as_a_plain_trial_failed(tmp_path):
    run = CountingRun()
    run_trial(composed("od.A=5"), tmp_path, run, ["od.A=5"], "3")  # a good earlier attempt
    with pytest.raises(TrialFailed, match=r"trial 3 \(od.A=-1\) failed: ConfigError") as info:
        run_trial(composed("od.A=-1"), tmp_path, run, ["od.A=-1"], "3")
    assert info.value.__cause__ is None and info.value.args == (str(info.value),)
    assert not (tmp_path / "metrics.json").exists()  # the earlier result is not mistaken for it
    assert not (tmp_path / ".complete.json").exists()
    assert "positive definite" in (tmp_path / "error.txt").read_text()
    status = json.loads((tmp_path / ".trial.json").read_text())
    assert status["status"] == "failed" and status["overrides"] == ["od.A=-1"]


def test_an_error_before_the_task_starts_still_leaves_a_traceback(tmp_path):
    def broken(cfg, run_dir):
        raise KeyError("no such object")

    with pytest.raises(TrialFailed, match="KeyError"):
        run_trial(composed(), tmp_path, broken, [], "0")
    assert "KeyError" in (tmp_path / "error.txt").read_text()


def test_hash_ignores_the_sweep_node_only(tmp_path):
    cfg = composed()
    h = config_hash(cfg)
    cfg.sweep.rerun = True
    assert config_hash(cfg) == h
    with open_dict(cfg):
        cfg.task.duration = 0.31
    assert config_hash(cfg) != h


def test_a_trial_completed_before_the_experiments_moved_is_not_run_again(tmp_path):
    """A run dir marked complete under the old ``emds_lab.tasks.*`` target names."""
    from omegaconf import OmegaConf

    from emds_lab.sweep.trial import legacy_config_hash, mark_complete
    from emds_lab.tasks.validation import targets

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["task=avoid_over", "task.duration=0.3"])
    old = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    old.task._target_ = "emds_lab.tasks.obstacles.AvoidOverTask"
    old.modulation._target_ = "emds_lab.tasks.components_exp2.over_obstacle_modulation"
    assert not any(t.startswith("emds_lab.experiments") for _, t in targets(old))
    assert legacy_config_hash(cfg) == config_hash(old) != config_hash(cfg)
    (tmp_path / "metrics.json").write_text('{"reached": false}')
    mark_complete(tmp_path, config_hash(old), [], 1.0)
    run = CountingRun()
    outcome = run_trial(cfg, tmp_path, run, [], "0")
    assert outcome.status == "skipped" and run.calls == 0
    assert outcome.metrics == {"reached": False}
    assert legacy_config_hash(composed("od.A=5")) is None  # fig1a names no moved component
