"""The true object poses reach only the task's metrics, termination and teachers.

The plant's ``ground_truth()`` is the one channel for them; the Observation carries no
object pose. A real search-and-grasp trial (PyBullet, particle filter, pf_covariance
signal) runs with the filter's update, the signal's update, the task's control step (the
attractor) and the DS evaluation instrumented: ``ground_truth()`` raises if any of them
calls it, and every Observation they see is checked for the true poses.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from emds_lab.ds import EMDS
from emds_lab.estimation import ParticleFilter
from emds_lab.experiments.exp1.search_grasp import SearchGraspTask
from emds_lab.paths import CONF_DIR
from emds_lab.signals.pf_covariance import PFCovarianceSignal
from emds_lab.sim.plant import PyBulletPlant
from emds_lab.tasks.kinematic import KinematicPlant
from emds_lab.tasks.runner import run_task
from emds_lab.types import Observation

#: What a plant may put in Observation.extra: sensor readings, no world state.
SENSOR_EXTRAS = {"q", "finger_closure", "finger_targets", "palm_orientation"}


def test_filter_signal_attractor_and_ds_never_read_the_ground_truth(monkeypatch):
    inside: list[str] = []  # the instrumented code paths currently running
    seen: dict[str, list[Observation]] = {}
    truths: list[np.ndarray] = []
    real_truth = PyBulletPlant.ground_truth

    def ground_truth(self):
        if inside:
            raise AssertionError(f"ground_truth() called from {inside[-1]}")
        truth = real_truth(self)
        truths.append(truth.object_poses.copy())
        return truth

    def instrument(cls, name):
        real = getattr(cls, name)

        @functools.wraps(real)
        def wrapper(*args, **kwargs):
            where = f"{cls.__name__}.{name}"
            seen.setdefault(where, []).extend(a for a in args if isinstance(a, Observation))
            inside.append(where)
            try:
                return real(*args, **kwargs)
            finally:
                inside.pop()

        monkeypatch.setattr(cls, name, wrapper)

    monkeypatch.setattr(PyBulletPlant, "ground_truth", ground_truth)
    instrument(ParticleFilter, "update")
    instrument(PFCovarianceSignal, "update")
    instrument(SearchGraspTask, "on_step")  # the attractor and the finger target
    instrument(EMDS, "velocity_at_h")
    instrument(EMDS, "h")

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["task.duration=2.0", "task.plot=false"])
    result = run_task(cfg, None)

    n_steps = len(result.trajectory.t)
    assert len(seen["ParticleFilter.update"]) == n_steps  # the filter saw every step
    assert len(seen["PFCovarianceSignal.update"]) == n_steps
    true_xy = truths[0][0, :2]
    for obs in seen["ParticleFilter.update"] + seen["PFCovarianceSignal.update"]:
        assert set(obs.extra) <= SENSOR_EXTRAS, sorted(obs.extra)
        for value in obs.extra.values():  # nor an array holding the object's position
            arr = np.asarray(value, dtype=float).ravel()
            assert not any(np.allclose(arr[i:i + 2], true_xy) for i in range(arr.size - 1))
    # ...while the metrics did get the truth, once per step, explicitly
    assert len(truths) >= len(result.trajectory.t)
    assert np.isfinite(result.trajectory.extra["estimate_error"]).all()
    assert result.metrics["final_estimate_error"] == pytest.approx(
        float(np.linalg.norm(result.trajectory.extra["estimate_error"][-1])))


def test_the_kinematic_plant_has_the_same_interface():
    """One plant interface: ground_truth() (no objects) and command(xdot, field)."""
    plant = KinematicPlant(dt=0.1, x0=[1.0, 0.0], method="rk4")
    plant.reset()
    assert plant.ground_truth().object_poses.shape == (0, 3)
    plant.command(np.zeros(2), lambda x: -x)  # RK4 integrates the field, not xdot
    plant.step()
    assert plant.observe().x[0] == pytest.approx(np.exp(-0.1), abs=1e-6)
    plant.command(np.array([1.0, 0.0]))  # no field: Euler on xdot
    plant.step()
    assert plant.observe().x[0] == pytest.approx(np.exp(-0.1) + 0.1, abs=1e-6)
