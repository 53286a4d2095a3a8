"""Fixed-step integration for kinematic rollouts of ``xdot = M(x, s(t)) f(x)``."""

from __future__ import annotations

from typing import Callable

import numpy as np

Field = Callable[[float, np.ndarray], np.ndarray]


def integrate_step(
    field: Field, t: float, x: np.ndarray, dt: float, method: str = "rk4"
) -> np.ndarray:
    """One step of explicit Euler or classic 4th-order Runge-Kutta.

    Parameters
    ----------
    field : callable
        ``field(t, x)``: the velocity, shape (d,), at time t and state x.
    t : float
    x : array, shape (d,)
    dt : float
    method : {"rk4", "euler"}
    """
    if method == "euler":
        return x + dt * field(t, x)
    if method == "rk4":
        k1 = field(t, x)
        k2 = field(t + 0.5 * dt, x + 0.5 * dt * k1)
        k3 = field(t + 0.5 * dt, x + 0.5 * dt * k2)
        k4 = field(t + dt, x + dt * k3)
        return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    raise ValueError(f"integration method must be 'rk4' or 'euler', got {method!r}")


def rollout(
    field: Field, x0: np.ndarray, dt: float, n_steps: int, method: str = "rk4", t0: float = 0.0
) -> np.ndarray:
    """Integrate from x0 for ``n_steps`` steps of ``dt``.

    Returns
    -------
    X : array, shape (n_steps + 1, d)
        The states, X[0] = x0.
    """
    if not dt > 0:
        raise ValueError(f"dt must be positive, got {dt}")
    x = np.asarray(x0, dtype=float).reshape(-1)
    X = np.empty((int(n_steps) + 1, x.size))
    X[0] = x
    for k in range(int(n_steps)):
        x = integrate_step(field, t0 + k * dt, x, dt, method)
        X[k + 1] = x
    return X
