"""Every config value is checked before the run, with one clear error (exit 2).

The table has one row per config or run-time case; most rows compose and validate
in-process (no physics), a few run the command line end to end. The bounds of
:mod:`emds_lab.tasks.limits` and the pairings of components have a row each in both.
"""

from __future__ import annotations

import gc
import json
import math
import os
import subprocess
import sys
import time
import tracemalloc

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from emds_lab.log.reader import read_run
from emds_lab.paths import CONF_DIR
from emds_lab.tasks.errors import ConfigError
from emds_lab.tasks.limits import MAX_MAGNITUDE, memory_estimate
from emds_lab.tasks.rollout import time_to_converge
from emds_lab.tasks.runner import run_task
from emds_lab.tasks.schemas import SCHEMAS, KinematicPlantConf
from emds_lab.tasks.validation import check_host, validate


def composed(*overrides: str):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=list(overrides))


# The limits (emds_lab.tasks.limits) and the pairings; each also run end to end below.
LIMIT_ROWS = [
    (["task=fig1a", "task.duration=3601"], "task.duration", "<= 3600"),
    (["task=fig1a", "plant.dt=1e-6"], "plant.dt", ">= 1e-05 s"),
    (["task=fig1a", "task.duration=3600", "plant.dt=1e-4"], "plant.dt", "at most 10000000 steps"),
    (["task=fig1a", "task.duration=3600", "plant.dt=0.002"], "plant.dt", "fits in 2 GiB"),
    (["task=search_grasp", "plant.world.dt=1e-6"], "plant.world.dt", ">= 1e-05 s"),
    (["task=search_grasp", "plant.plant.control_period=1e-6"], "plant.plant.control_period",
     ">= 1e-05 s"),
    (["task=search_grasp", "estimator.n_particles=1000000"], "estimator.n_particles",
     "fits in 2 GiB"),
    (["task=search_grasp", "estimator.recovery_candidates=100000000"],
     "estimator.recovery_candidates", "fits in 2 GiB"),
    (["task=search_grasp", "+estimator.clone.field_spacing=0.0001"],
     "estimator.clone.field_spacing", ">= 0.002"),
    (["task=fig1a", "od.A=1e308"], "od.A", "magnitude <= 1e+06"),
    (["task=fig1a", "task.x0=[1e308,1e308]"], "task.x0[0]", "magnitude <= 1e+06"),
    (["task=fig1a", "log.live_wait_s=1e5"], "log.live_wait_s", "<= 3600"),
    (["task=fig1a", "+sed=1"], "sed", "one of the top-level keys"),
    (["task=fig1a", "+evil={_target_: os.getcwd}"], "evil", "one of the top-level keys"),
    (["task=fig1a", "~od"], "od", "a component"),
    (["task=fig1a", "~plant"], "plant", "a component"),
    (["task=fig1a", "~log"], "log", "deleted"),
    (["task=fig1a", "~seed"], "seed", "deleted"),
    (["task=rollout", "signal=contact_timer"], "signal", "reports no wrist force-torque"),
    (["task=rollout", "signal=contact_angle"], "signal", "reports no wrist force-torque"),
    (["task=avoid_over", "plant.plant.read_wrench=false"], "plant.plant.read_wrench",
     "true: signal"),
    (["task=search_grasp", "plant.world.objects=[]"], "plant.world.objects",
     "at least one object"),
]

# (overrides, the key the error names, words of what it expected)
ROWS = LIMIT_ROWS + [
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


# --- the limits and pairings end to end -----------------------------------------------------
def _config_error_line(*args: str) -> tuple[str, float]:
    """Run ``emds-lab ARGS`` without a display; assert exit 2 and one line; that line and the
    seconds it took."""
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env.update(MPLBACKEND="Agg", HYDRA_FULL_ERROR="0")
    start = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "emds_lab.cli.main", *args], capture_output=True,
                          text=True, timeout=120, env=env)
    seconds = time.monotonic() - start
    assert proc.returncode == 2, (proc.returncode, proc.stdout[-2000:], proc.stderr[-2000:])
    assert "Traceback" not in proc.stdout + proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("emds-lab: config error: "), proc.stderr
    return lines[0], seconds


@pytest.mark.parametrize("overrides,key,expected", LIMIT_ROWS + [
    (["task=search_grasp", "plant.world.gui=true"], "plant.world.gui", "without a display"),
], ids=[" ".join(r[0]) for r in LIMIT_ROWS] + ["gui without a display"])
def test_cli_refuses_a_value_over_its_bound_in_one_line(overrides, key, expected, tmp_path):
    line, _ = _config_error_line(*overrides, f"hydra.run.dir={tmp_path}")
    assert line.startswith(f"emds-lab: config error: {key}: expected ") and expected in line
    assert not (tmp_path / "metrics.json").exists()


@pytest.mark.parametrize("group", ["estimator", "od"])
def test_cli_a_group_set_to_null_is_a_config_error(group, tmp_path):
    line, _ = _config_error_line("task=search_grasp", f"{group}=null", f"hydra.run.dir={tmp_path}")
    assert line.startswith(f"emds-lab: config error: {group}: expected an option of "
                           f"conf/{group}/ (") and line.endswith("got null")


@pytest.mark.parametrize("mode,key", [([], "hydra.run.dir"), (["-m"], "hydra.sweep.dir")])
def test_cli_unwritable_run_dir_is_a_config_error(mode, key):
    line, _ = _config_error_line(*mode, "task=fig1a", f"{key}=/proc/self/x")
    assert f"{key}: expected a directory this user can create and write" in line
    assert "/proc/self/x" in line


@pytest.mark.parametrize("overrides", [
    ["task=search_grasp", "estimator.n_particles=100000000", "task.duration=3600"],
    ["task=fig1a", "task.duration=3600", "plant.dt=1e-5"],
])
def test_a_run_too_big_is_refused_in_the_time_of_a_check(overrides):
    cfg = composed(*overrides)
    start = time.monotonic()
    with pytest.raises(ConfigError, match="expected a"):
        validate(cfg)
    assert time.monotonic() - start < 2.0


def test_run_task_refuses_an_unwritable_run_dir():
    cfg = composed("task=fig1a")
    with pytest.raises(ConfigError, match="run directory '/proc/self/x/run': expected a "
                                          "directory this user can create and write"):
        run_task(cfg, "/proc/self/x/run")


def test_gui_needs_a_display(monkeypatch):
    cfg = composed("task=search_grasp", "plant.world.gui=true")
    validate(cfg)  # a config rule would refuse it on every machine; this is the host's
    monkeypatch.delenv("DISPLAY", raising=False)
    with pytest.raises(ConfigError, match="^plant.world.gui: expected false on a machine "
                                          "without a display"):
        check_host(cfg)
    monkeypatch.setenv("DISPLAY", ":0")
    check_host(cfg)


def test_shipped_configs_fit_the_memory_limit_with_an_hour_simulated():
    for task in ("fig1a", "search_grasp", "avoid_over"):
        validate(composed(f"task={task}", "task.duration=3600"))


def test_a_seed_has_no_magnitude_bound():
    validate(composed("task=fig1a", "seed=123456789012"))
    validate(composed("task=learn_od", "od=fit", "od.demos=x.npz", "od.seed=123456789012"))


def test_values_at_the_magnitude_bound_give_finite_velocities():
    cfg = composed("task=fig1a", f"od.A={MAX_MAGNITUDE}", f"task.x0=[{MAX_MAGNITUDE},"
                   f"{-MAX_MAGNITUDE}]", f"od.attractor=[{-MAX_MAGNITUDE},{MAX_MAGNITUDE}]")
    validate(cfg)
    from emds_lab.tasks.base import build_ds

    ds = build_ds(cfg)
    v = ds.velocity(np.array(cfg.task.x0, dtype=float), np.zeros(1))
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(ds.matrix(np.array(cfg.task.x0), 0.0)))


def test_memory_per_kinematic_step_is_within_the_declared_estimate(monkeypatch):
    """The memory the loop holds per step, measured on a run, against ``_step_bytes_``."""
    from emds_lab.tasks.loop import Trajectory

    held: dict[int, int] = {}  # steps -> bytes traced when the loop hands them over
    start = [0]  # bytes traced when the run starts
    from_steps = Trajectory.from_steps.__func__

    def recording(cls, steps):
        held[len(steps)] = tracemalloc.get_traced_memory()[0] - start[0]
        return from_steps(cls, steps)

    monkeypatch.setattr(Trajectory, "from_steps", classmethod(recording))
    tracemalloc.start()
    try:
        for duration in (0.5, 0.5, 2.5):  # the first run fills the caches
            cfg = composed("task=fig1a", f"task.duration={duration}", "task.plot=false",
                           "log.enabled=false")
            gc.collect()
            start[0] = tracemalloc.get_traced_memory()[0]
            run_task(cfg, run_dir=None)
    finally:
        tracemalloc.stop()
    (steps_a, bytes_a), (steps_b, bytes_b) = sorted(held.items())
    measured = (bytes_b - bytes_a) / (steps_b - steps_a)
    assert 0 < measured <= KinematicPlantConf._step_bytes_, measured
    plain = {"task": {"duration": 2.5}, "plant": {"_target_": KinematicPlantConf._target_,
                                                   "dt": 0.005}}
    estimate = memory_estimate(plain, SCHEMAS, 2.5)["plant.dt"][1]
    assert estimate == pytest.approx(500 * KinematicPlantConf._step_bytes_)
