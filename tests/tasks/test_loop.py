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


def test_the_loop_freezes_the_setup_heap_and_gives_it_back():
    """run_loop parks what existed before it in the GC's permanent generation while it runs,
    unfreezes it after, and leaves an outside freeze alone."""
    import gc

    from emds_lab.tasks import loop

    gc.unfreeze()  # whatever an earlier in-process sweep froze
    seen = []
    with loop._setup_frozen():
        seen.append(gc.get_freeze_count())
    assert seen[0] > 0 and gc.get_freeze_count() == 0
    gc.freeze()
    try:
        outside = gc.get_freeze_count()
        with loop._setup_frozen():
            pass
        assert gc.get_freeze_count() == outside  # not unfrozen by the loop
    finally:
        gc.unfreeze()


class Interrupting:
    """Observer that stops the run with Ctrl-C at step ``at``."""

    def __init__(self, at):
        self.at = at

    def on_step(self, step):
        if step.k == self.at:
            raise KeyboardInterrupt


def test_every_loop_state_is_logged_in_order_even_when_a_run_is_interrupted(tmp_path):
    """The loop logger writes its state messages in groups; the loop flushes the group it
    holds however the run ends, so the log has every step up to the interrupt, in order."""
    import json

    import pytest
    from mcap.reader import make_reader

    from emds_lab.tasks.runner import STATE_TOPIC

    cfg = compose_task("task=fig1b", "task.plot=false")
    full = run_task(cfg, tmp_path / "full")
    with pytest.raises(KeyboardInterrupt):
        run_task(cfg, tmp_path / "cut", observers=[Interrupting(at=57)])
    for name, n in (("full", len(full.trajectory.t)), ("cut", 58)):
        with open(tmp_path / name / "run.mcap", "rb") as fh:  # in file order
            t = [json.loads(message.data)["t"] for _, _, message in
                 make_reader(fh).iter_messages(topics=[STATE_TOPIC], log_time_order=False)]
        assert len(t) == n and t == sorted(t), name


class FailingTwice:
    """Observer whose step raises, and whose flush raises too."""

    def on_step(self, step):
        if step.k == 3:
            raise RuntimeError("the step's own error")

    def flush(self):
        raise OSError("disk full while flushing")


def test_a_failing_flush_does_not_hide_the_loops_own_error():
    import pytest

    cfg = compose_task("task=fig1b", "task.plot=false")
    with pytest.raises(RuntimeError, match="the step's own error"):
        run_task(cfg, None, observers=[FailingTwice()])
