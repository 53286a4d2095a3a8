"""The kinematic plant: the DS state is integrated exactly as commanded (no physics)."""

from __future__ import annotations

from typing import Callable

import numpy as np

from emds_lab.ds.integrate import integrate_step
from emds_lab.types import GroundTruth, Observation, VelocityField


class KinematicPlant:
    """Integrates ``xdot`` with a fixed step (the paper's 2-D figures).

    With ``method="euler"`` the commanded velocity is applied for one step. With
    ``method="rk4"`` the plant integrates the field that comes with the command (the DS
    with the current s held: zero-order hold of the signal over the step) with classic
    Runge-Kutta; a command without a field is applied as Euler.

    Parameters
    ----------
    dt : float
        Step in seconds.
    x0 : array, shape (d,)
        Initial state (tasks may override it through :meth:`reset`).
    method : {"rk4", "euler"}
    """

    def __init__(self, dt: float, x0: list[float] | None = None, method: str = "rk4") -> None:
        if not dt > 0:
            raise ValueError(f"plant.dt must be positive, got {dt}")
        if method not in ("rk4", "euler"):
            raise ValueError(f"plant.method must be 'rk4' or 'euler', got {method!r}")
        self.dt = float(dt)
        self.method = method
        self._x0 = None if x0 is None else np.asarray(x0, dtype=float)
        self._field: Callable[[float, np.ndarray], np.ndarray] | None = None
        self._xdot = None
        self.t = 0.0
        self.x = None

    def reset(self, x0: np.ndarray | None = None) -> Observation:
        x0 = self._x0 if x0 is None else np.asarray(x0, dtype=float)
        if x0 is None:
            raise ValueError("KinematicPlant needs an initial state: set plant.x0 or task.x0")
        self.t, self._k, self.x = 0.0, 0, x0.astype(float).copy()
        self._xdot = np.zeros_like(self.x)
        return self.observe()

    def observe(self) -> Observation:
        return Observation(t=self.t, x=self.x.copy(), xdot=self._xdot.copy())

    def ground_truth(self) -> GroundTruth:
        """No objects: ``object_poses`` has shape (0, 3)."""
        return GroundTruth(t=self.t, object_poses=np.zeros((0, 3)))

    def command(self, xdot_des: np.ndarray, field: VelocityField | None = None) -> None:
        """The velocity for the next step and, for RK4, the DS it came from (s held)."""
        self._xdot = np.asarray(xdot_des, dtype=float)
        self._field = None if field is None else (lambda t, x: field(x))

    def step(self) -> None:
        if self.method == "rk4" and self._field is not None:
            self.x = integrate_step(self._field, self.t, self.x, self.dt, "rk4")
        else:
            self.x = self.x + self.dt * self._xdot
        self._k += 1
        self.t = self._k * self.dt

    def close(self) -> None:
        pass
