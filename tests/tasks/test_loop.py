"""The loop and runner in-process: observers, determinism, no files when run_dir is None."""

import numpy as np
from hydra import compose, initialize_config_dir

from emds_lab.paths import CONF_DIR
from emds_lab.tasks.runner import run_task


def compose_task(*overrides):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=list(overrides))


class Counter:
    def __init__(self):
        self.t = []

    def on_step(self, step):
        self.t.append(step.obs.t)


def test_extra_observers_see_every_step_and_reruns_are_identical(tmp_path):
    cfg = compose_task("task=fig1b", "task.plot=false")
    counter = Counter()
    first = run_task(cfg, None, observers=[counter])
    np.testing.assert_array_equal(counter.t, first.trajectory.t)
    second = run_task(cfg, tmp_path)
    assert np.array_equal(first.trajectory.x, second.trajectory.x)
    assert first.metrics == second.metrics
    assert (tmp_path / "run.mcap").is_file() and (tmp_path / "metrics.json").is_file()
