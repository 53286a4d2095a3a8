"""The data that flows around the one closed loop.

Every task is the same loop (see README, "Architecture")::

    obs    = plant.observe()
    belief = estimator.update(obs)            # optional
    s      = signal.update(obs.t, obs, belief)
    xdot   = emds.velocity(obs.x, s)
    plant.command(xdot, field); plant.step()

The true state of the world (object poses) is not part of the Observation: it is a
separate :class:`GroundTruth` that the loop hands only to the task's metrics,
termination and scripted teachers (``Task.on_truth``), never to the estimator, the
signal or the attractor logic.

These types are plain dataclasses with numpy arrays so that every layer
(signals, estimation, sim, tasks) can share them without importing each other.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, runtime_checkable

import numpy as np


@dataclass
class Contact:
    """One sensed contact point, as a tactile array or a force sensor reports it.

    Attributes
    ----------
    link : str
        Name of the sensing link (a phalanx, the palm, the probe).
    position : array, shape (3,)
        World position of the contact point.
    normal : array, shape (3,)
        Unit contact normal in the world frame, pointing from the touched
        object towards the sensing link.
    force : float
        Normal force magnitude in newtons (>= 0).
    """

    link: str
    position: np.ndarray
    normal: np.ndarray
    force: float


@dataclass
class Observation:
    """What the plant reports at one control step.

    Attributes
    ----------
    t : float
        Time in seconds since the start of the run.
    x : array, shape (d,)
        The DS state (2-D point, end-effector position, ...).
    xdot : array, shape (d,)
        Measured velocity of the state.
    contacts : list of Contact
        Contacts sensed during the last step (empty for kinematic plants).
    wrench : array, shape (6,) or None
        Force-torque sensor reading (force, torque) in the world frame, if any.
    extra : dict
        Plant-specific sensor extras (joint positions, finger closure, ...); never the
        true object poses (see :class:`GroundTruth`).
    """

    t: float
    x: np.ndarray
    xdot: np.ndarray
    contacts: list[Contact] = field(default_factory=list)
    wrench: np.ndarray | None = None
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class GroundTruth:
    """The simulator's true state of the world at one step, for metrics and teachers only.

    Attributes
    ----------
    t : float
        Time in seconds since the start of the run.
    object_poses : array, shape (n_objects, 3)
        Planar poses (x in m, y in m, yaw in rad) of the objects (obstacles included), in
        the world frame; shape (0, 3) for a plant without objects.
    object_world_poses : list of (position, quaternion)
        6-D poses: position (3,) in m and orientation quaternion (x, y, z, w), world frame.
    """

    t: float
    object_poses: np.ndarray
    object_world_poses: list[tuple[tuple[float, ...], tuple[float, ...]]] = field(
        default_factory=list)


#: The DS at this step's s: x, shape (d,) -> xdot, shape (d,).
VelocityField = Callable[[np.ndarray], np.ndarray]


@dataclass
class Belief:
    """A particle belief over an object's planar pose (x, y, yaw).

    Attributes
    ----------
    particles : array, shape (n_particles, 3)
    weights : array, shape (n_particles,)
        Normalised weights (sum to 1).
    mean : array, shape (3,)
        Weighted mean; the yaw component is a circular mean.
    covariance : array, shape (3, 3)
        Weighted covariance (yaw residuals wrapped to [-pi, pi]).
    updated : bool
        True when the filter ran a measurement update on this step.
    """

    particles: np.ndarray
    weights: np.ndarray
    mean: np.ndarray
    covariance: np.ndarray
    updated: bool = False
    extra: dict[str, Any] = field(default_factory=dict)


@runtime_checkable
class Plant(Protocol):
    """What the loop drives: a kinematic integrator or a simulated robot.

    ``command`` receives the desired velocity and the DS it came from with this step's s
    held (zero-order hold over the step); a plant that integrates the DS itself (the
    kinematic plant with RK4) uses the field, a plant that tracks a velocity (the robot's
    controller) uses ``xdot_des``. ``ground_truth`` is the simulator's true state, read by
    the loop for the task's metrics and teachers only.
    """

    dt: float

    def reset(self, x0: np.ndarray | None = None) -> Observation: ...

    def observe(self) -> Observation: ...

    def ground_truth(self) -> GroundTruth: ...

    def command(self, xdot_des: np.ndarray, field: VelocityField | None = None) -> None: ...

    def step(self) -> None: ...

    def close(self) -> None: ...


@runtime_checkable
class Signal(Protocol):
    """An s-source: maps what the loop knows to the external signal s."""

    dim: int

    def reset(self) -> None: ...

    def update(self, t: float, observation: Observation, belief: Belief | None) -> np.ndarray:
        """Return s, shape (dim,)."""
        ...


@runtime_checkable
class Estimator(Protocol):
    """Optional state estimator (e.g. the particle filter over object pose)."""

    def reset(self) -> Belief: ...

    def update(self, observation: Observation) -> Belief: ...
