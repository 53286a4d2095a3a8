"""Issue 11: every config value is checked before the run, with one clear error (exit 2).

The table has one row per config or run-time case of the issue; most rows compose and
validate in-process (no physics), a few run the command line end to end.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from emds_lab.log.reader import read_run
from emds_lab.paths import CONF_DIR
from emds_lab.tasks.errors import ConfigError
from emds_lab.tasks.rollout import time_to_converge
from emds_lab.tasks.runner import run_task
from emds_lab.tasks.validation import validate


def composed(*overrides: str):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=list(overrides))


# (overrides, the key the error names, words of what it expected)
ROWS = [
    (["task=fig1a", "od.A=nan"], "od.A", "finite"),
    (["task=fig1a", "task.x0=[nan,0.2]"], "task.x0[0]", "finite"),
    (["task=fig1a", "seed=-1"], "seed", "integer >= 0"),
    (["task=fig1a", "task.x0=[1.0,0.2,0.3]"], "task.x0", "2 values"),
    (["task=fig1a", "plant.x0=[1.0,0.2,0.3]"], "plant.x0", "2 values"),
    (["task=fig1a", "task.duration=inf"], "task.duration", "finite"),
    (["task=fig1a", "task.duration=-1"], "task.duration", "> 0"),
    (["task=fig1a", "log.flush_interval_s=-1"], "log.flush_interval_s", "> 0"),
    (["task=fig1a", "log.state_every=0"], "log.state_every", ">= 1"),
    (["task=learn_gpmds"], "task.learn.od_artifact", "a value"),
    (["task=learn_od", "task.learn.demos=${emds_data:no_such.npz}"], "task.learn.demos",
     "a file shipped"),
    (["task=fig1a", "+modulation.locality.radus=1"], "modulation.locality.radus", "radius"),
    (["task=fig1a", "+od.max_sped=1"], "od.max_sped", "max_speed"),
    (["task=fig1a", "od.max_speed=-0.1"], "od.max_speed", "> 0"),
    (["task=fig1a", "task.tolerance=-0.001"], "task.tolerance", "> 0"),
    (["task=fig1a", "plant.dt=5.0"], "plant.dt", "<= task.duration"),
    (["task=fig1a", "modulation.kappa_min=-1.5"], "modulation.kappa_min", "(-1.0, 0.0]"),
    (["task=fig1a", "modulation.dim=3"], "modulation.dim", "2"),
    (["task=fig1a", "od.A=[[1,0],[0,1],[0,0]]"], "od.A", "2x2"),
    (["task=fig1a", "signal.t1=0.05"], "signal.t1", "> signal.t0"),
    (["task=search_grasp", "task.tolerance=-1"], "task.tolerance", "> 0"),
    (["task=search_grasp", "task.x0=[0.45,-0.25]"], "task.x0", "3 values"),
    (["task=search_grasp", "plant.world.dt=50"], "plant.world.dt", "<= task.duration"),
    (["task=search_grasp", "plant.plant.controller.max_speed=nan"],
     "plant.plant.controller.max_speed", "finite"),
    (["task=search_grasp", "plant.plant.controller.max_speed=-0.07"], "plant.plant",
     "controller.max_speed must be > 0"),
    (["task=search_grasp", "+plant.plant.controller.max_sped=1"], "plant.plant", "max_sped"),
    (["task=search_grasp", "+estimator.clone.query_distanc=0.1"],
     "estimator.clone.query_distanc", "query_distance"),
    (["task=teach_hs_exp1", "task.teacher.sigma_low=-1"], "task.teacher.sigma_low", "> 0"),
    (["task=teach_hs_exp1", "+task.gp.length_scal=1"], "task.gp.length_scal", "length_scale"),
    (["task=avoid_over", "task.reach_tolerance=-0.01"], "task.reach_tolerance", "> 0"),
    (["task=avoid_over", "modulation.max_speed=-0.07"], "modulation.max_speed", "> 0"),
]


@pytest.mark.parametrize("overrides,key,expected", ROWS,
                         ids=[" ".join(r[0]) for r in ROWS])
def test_bad_value_is_one_config_error_naming_the_key(overrides, key, expected):
    cfg = composed(*overrides)
    with pytest.raises(ConfigError) as info:
        validate(cfg)
    message = str(info.value)
    assert message.startswith(f"{key}: expected "), message
    assert expected in message
    assert "\n" not in message


def test_shipped_configs_pass():
    for task in ("fig1a", "fig1b", "fig1c", "fig1d", "search_grasp", "teach_hs_exp1",
                 "avoid_over", "navigate_angle", "teach_avoid_over", "learn_od", "learn_hs"):
        validate(composed(f"task={task}"))


def test_time_to_converge_is_none_for_a_diverged_run():
    t = np.linspace(0.0, 1.0, 5)
    assert time_to_converge(t, np.full(5, np.nan), 1e-3) is None


def test_config_error_reaches_run_mcap_and_error_txt(tmp_path):
    cfg = composed("task=fig1a", "task.duration=-1")
    with pytest.raises(ConfigError):
        run_task(cfg, tmp_path)
    logs = [m["message"] for _, m in read_run(tmp_path).messages("/log")]
    assert any("task.duration" in line and "config error" in line for line in logs), logs
    assert "task.duration" in (tmp_path / "error.txt").read_text()


def test_builder_bug_is_a_run_failure_not_a_config_error(tmp_path):
    cfg = composed("task=fig1a", "od._target_=tests.tasks.buggy_builders.od_with_a_bug")
    with pytest.raises(KeyError):
        run_task(cfg, tmp_path)
    error = (tmp_path / "error.txt").read_text()
    assert "Traceback" in error and "od_with_a_bug" in error
    logs = [m["message"] for _, m in read_run(tmp_path).messages("/log")]
    assert any("run failed" in line and "od_with_a_bug" in line for line in logs), logs


# --- end to end: what the user sees ------------------------------------------------------
@pytest.mark.parametrize("override,first_words", [
    ("seed=-1", "emds-lab: config error: seed: expected an integer >= 0, got -1"),
    ("task.duration=-1", "emds-lab: config error: task.duration: expected"),
    ("+modulation.locality.radus=1", "emds-lab: config error: modulation.locality.radus"),
    ("od.max_sped=1.0", "emds-lab: config error: od.max_sped: expected one of the keys"),
])
def test_cli_prints_one_line_and_exits_2(cli, tmp_path, override, first_words):
    proc = cli("emds_lab.cli", "task=fig1a", override, f"hydra.run.dir={tmp_path}")
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(first_words), proc.stderr
    assert "Traceback" not in proc.stderr


def test_cli_builder_bug_exits_1_with_traceback_in_error_txt(cli, tmp_path):
    proc = cli("emds_lab.cli", "task=fig1a",
               "od._target_=tests.tasks.buggy_builders.od_with_a_bug", f"hydra.run.dir={tmp_path}")
    assert proc.returncode == 1, proc.stderr
    assert "config error" not in proc.stderr
    assert "od_with_a_bug" in (tmp_path / "error.txt").read_text()


def test_cli_metrics_are_strict_and_consistent_json(cli, tmp_path):
    proc = cli("emds_lab.cli", "task=fig1a", "task.duration=0.05", "task.plot=false",
               f"hydra.run.dir={tmp_path}")
    assert proc.returncode == 0, proc.stderr

    def strict(text):
        return json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON {c}"))

    printed = strict(proc.stdout.strip().splitlines()[-1])
    saved = strict((tmp_path / "metrics.json").read_text())
    assert printed["converged"] is False and printed["time_to_converge"] is None
    assert saved["converged"] is False and saved["time_to_converge"] is None
    assert all(not isinstance(v, float) or math.isfinite(v) for v in saved.values())


# --- one exit-code contract: 0 done, 1 the run failed, 2 bad input ----------------------
def test_every_command_exits_2_on_bad_input(cli, tmp_path):
    from emds_lab.cli.bench import main as bench_main
    from emds_lab.cli.replay import main as replay_main
    from emds_lab.cli.report import main as report_main

    assert replay_main([str(tmp_path / "no_such_run")]) == 2
    (tmp_path / "empty").mkdir()
    assert report_main([str(tmp_path / "empty")]) == 2
    with pytest.raises(SystemExit) as info:
        bench_main(["no_such_benchmark"])
    assert info.value.code == 2
    assert cli("emds_lab.cli", "task=no_such_task",
               f"hydra.run.dir={tmp_path}").returncode == 2


def test_strict_json_replaces_non_finite_numbers():
    from emds_lab.tasks.errors import strict_json

    data = {"a": float("nan"), "b": [1.0, float("inf")], "c": {"d": np.float64("-inf")}}
    assert json.dumps(strict_json(data), allow_nan=False) == \
        '{"a": null, "b": [1.0, null], "c": {"d": null}}'


def test_missing_artifact_is_a_config_error(tmp_path):
    cfg = composed("task=rollout", "od=learned", f"od.path={tmp_path / 'no_such_od.json'}")
    with pytest.raises(ConfigError, match="^od: .*no_such_od.json"):
        run_task(cfg, run_dir=None)
