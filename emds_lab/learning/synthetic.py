"""Synthetic demonstrations from a known ground-truth DS (for tests and examples)."""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from emds_lab.ds import rodrigues, rollout

from .demonstrations import Demonstration

__all__ = ["make_demonstrations", "CurvedDS", "handwriting_demonstrations",
           "reaching_demonstrations"]


def make_demonstrations(
    ds: Callable[[np.ndarray], np.ndarray],
    starts: Sequence[np.ndarray] | np.ndarray,
    dt: float,
    n_steps: int,
    noise_std: float = 0.0,
    rng: np.random.Generator | None = None,
    velocity_noise_std: float = 0.0,
    signal: Callable[[np.ndarray], np.ndarray] | None = None,
) -> list[Demonstration]:
    """Roll out a ground-truth DS from each start point.

    Parameters
    ----------
    ds : callable
        The ground truth: ``ds(x)`` (d,) -> (d,) (an original dynamics, or
        ``lambda x: emds.velocity_at_h(x, h)``); when ``signal`` is given it is called
        as ``ds(x, s(t))`` instead (e.g. ``emds.velocity``), so the demonstrations follow
        the signal.
    starts : array, shape (n_demos, d)
    dt : float
        Sampling period (RK4 integration step).
    n_steps : int
        Steps per demonstration (T = n_steps + 1 points).
    noise_std : float
        Std of Gaussian noise added to the recorded positions.
    rng : numpy.random.Generator, optional
        Needed when any noise is non-zero.
    velocity_noise_std : float
        Std of Gaussian noise added to the recorded (exact) velocities.
    signal : callable, optional
        ``signal(t)`` for a scalar t returns s, shape (m,); recorded as the
        demonstration's ``s`` (T, m).

    Returns
    -------
    list of Demonstration
        With ``vel`` = the exact field at the noise-free states (plus velocity noise).
    """
    if (noise_std > 0 or velocity_noise_std > 0) and rng is None:
        raise ValueError("noise_std or velocity_noise_std > 0 needs an explicit rng")
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    t = dt * np.arange(int(n_steps) + 1)
    demos = []

    def field(t_: float, x: np.ndarray) -> np.ndarray:
        return ds(x) if signal is None else ds(x, np.atleast_1d(signal(t_)))

    for i, x0 in enumerate(starts):
        pos = rollout(field, x0, dt, n_steps)
        vel = np.array([field(tk, x) for tk, x in zip(t, pos)])
        if noise_std > 0:
            pos = pos + rng.normal(0.0, noise_std, pos.shape)
        if velocity_noise_std > 0:
            vel = vel + rng.normal(0.0, velocity_noise_std, vel.shape)
        s = None if signal is None else np.array([np.atleast_1d(signal(tk)) for tk in t], float)
        demos.append(Demonstration.from_arrays(t, pos, vel, s, source=f"synthetic[{i}]"))
    return demos


class CurvedDS:
    """A globally stable nonlinear 2-D/3-D ground truth: ``xdot = -A(x) (x - x*)``.

    ``A(x) = rate * (I + curl * J(x))`` where J rotates in the first two coordinates by an
    amount that fades with ``exp(-|x - x*|^2 / (2 width^2))``, so trajectories curve far
    from the attractor and arrive straight. The symmetric part of A(x) is ``rate * I``
    (J is skew), so ``|x - x*|^2`` is a Lyapunov function.

    Parameters
    ----------
    attractor : array, shape (d,)
    rate : float
    curl : float
        Strength of the far-field rotation.
    width : float
    """

    def __init__(self, attractor: np.ndarray, rate: float = 1.0, curl: float = 1.5,
                 width: float = 0.5) -> None:
        self.attractor = np.asarray(attractor, dtype=float).reshape(-1)
        self.dim = self.attractor.size
        self.rate, self.curl, self.width = float(rate), float(curl), float(width)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(x, dtype=float))
        Z = X - self.attractor
        r2 = np.sum(Z**2, axis=1)
        c = self.curl * (1.0 - np.exp(-0.5 * r2 / self.width**2))
        V = -self.rate * Z
        V[:, 0] += self.rate * c * Z[:, 1]
        V[:, 1] -= self.rate * c * Z[:, 0]
        return V[0] if np.ndim(x) == 1 else V


# -- handwriting-like 2-D shapes (the learning benchmark's data) ------------------------------
SHAPES: dict[str, np.ndarray] = {
    # way points in mm, ending at the attractor (0, 0)
    "loop": np.array([[-100.0, 0.0], [-45.0, 5.0], [-20.0, 35.0], [-45.0, 50.0],
                      [-60.0, 25.0], [-35.0, -10.0], [0.0, 0.0]]),
    "corners": np.array([[-100.0, 80.0], [-70.0, 0.0], [-40.0, 70.0], [-20.0, 10.0],
                         [0.0, 0.0]]),
    "s_curve": np.array([[-100.0, 40.0], [-75.0, 65.0], [-50.0, 30.0], [-35.0, -20.0],
                         [-12.0, -25.0], [0.0, 0.0]]),
}
_SMOOTH = {"loop": True, "corners": False, "s_curve": True}


def _path(name: str, u: np.ndarray) -> np.ndarray:
    """Point of shape ``name`` at arc-length fraction u in [0, 1] (spline or polyline)."""
    from scipy.interpolate import CubicSpline

    P = SHAPES[name]
    chord = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))]
    chord /= chord[-1]
    if not _SMOOTH[name]:  # sharp corners: straight segments
        return np.column_stack([np.interp(u, chord, P[:, j]) for j in range(2)])
    return CubicSpline(chord, P, bc_type="natural")(u)


def handwriting_demonstrations(
    name: str, rng: np.random.Generator, n_demos: int = 7, n_points: int = 200,
    duration: float = 2.0, noise_mm: float = 0.3, unit: float = 1.0,
) -> list[Demonstration]:
    """Demonstrations of a handwriting-like 2-D shape (``"loop"``, ``"corners"``, ``"s_curve"``).

    Each demonstration is the shape rotated by up to 5 degrees and scaled by up to 5 %
    about the attractor, traversed with a bell-shaped speed profile (at rest at both
    ends, like handwriting data) under a random time warp and a +-10 % duration change,
    with Gaussian position noise of ``noise_mm``. Positions are in mm times ``unit``
    (``unit=1e-3`` gives metres), times in seconds.
    """
    demos = []
    for i in range(n_demos):
        T = duration * rng.uniform(0.9, 1.1)
        t = np.linspace(0.0, T, n_points)
        s = t / T
        a = rng.uniform(-0.6, 0.6)
        warped = s + a * s * (1.0 - s)  # monotone time warp (|a| < 1)
        u = warped * warped * (3.0 - 2.0 * warped)
        ang = np.deg2rad(rng.uniform(-5.0, 5.0))
        R = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
        pos = rng.uniform(0.95, 1.05) * _path(name, u) @ R.T
        pos = pos + rng.normal(0.0, noise_mm, pos.shape)
        demos.append(Demonstration.from_arrays(t, pos * unit, source=f"{name}[{i}]"))
    return demos


# -- reaching motions in 3-D, demonstrated by hand (the learning benchmark's 3-D data) -------
TASKS_3D: dict[str, np.ndarray] = {
    # way points in mm, ending at the attractor (0, 0, 0)
    "over": np.array([[-300.0, -80.0, 40.0], [-230.0, -40.0, 170.0], [-110.0, 0.0, 210.0],
                      [-20.0, 10.0, 120.0], [0.0, 0.0, 0.0]]),
    "around": np.array([[-250.0, 150.0, 60.0], [-80.0, 230.0, 90.0], [90.0, 150.0, 110.0],
                        [110.0, 30.0, 60.0], [0.0, 0.0, 0.0]]),
    "corkscrew": np.array([[-280.0, 0.0, 200.0], [-200.0, 90.0, 130.0],
                           [-120.0, 0.0, 80.0], [-60.0, -70.0, 50.0], [-15.0, 0.0, 15.0],
                           [0.0, 0.0, 0.0]]),
    "insert": np.array([[-150.0, -250.0, 150.0], [-20.0, -160.0, 120.0], [30.0, -60.0, 60.0],
                        [0.0, -40.0, 10.0], [0.0, -15.0, 0.0], [0.0, 0.0, 0.0]]),
}


def _curve(P: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Natural cubic spline through the way points P (m, d) by chord length, at u in [0, 1]."""
    from scipy.interpolate import CubicSpline

    chord = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))]
    return CubicSpline(chord / chord[-1], P, bc_type="natural")(u)


def reaching_demonstrations(
    name: str, rng: np.random.Generator, n_demos: int | None = None, rate: float = 60.0,
    duration: float = 4.0, noise_mm: float = 0.5, start_spread: float = 0.15,
    unit: float = 1.0,
) -> list[Demonstration]:
    """Human-like demonstrations of a 3-D reaching motion of :data:`TASKS_3D`.

    Each demonstration starts somewhere in a region round the task's first way point (an
    offset of up to ``start_spread`` times the path's size, fading along the path as
    ``(1 - u)^2``) and ends at the attractor, the origin; the whole path is turned by up to
    8 degrees and scaled by up to 8 % about it. It is traversed with a bell-shaped speed
    profile (at rest at both ends) times a hesitation (the speed drops by 30-80 % round a
    random moment and picks up again), under a random monotone time warp, in a duration
    varying by +-25 % round ``duration``, sampled at ``rate`` Hz, with Gaussian position
    noise of ``noise_mm``. ``n_demos`` None: 5 to 9, drawn. Positions in mm times ``unit``,
    times in seconds.
    """
    P = TASKS_3D[name]
    size = float(np.max(np.linalg.norm(P - P[-1], axis=1)))
    n = int(rng.integers(5, 10)) if n_demos is None else int(n_demos)
    demos = []
    for i in range(n):
        T = duration * rng.uniform(0.75, 1.25)
        t = np.arange(int(round(T * rate)) + 1) / rate
        s = t / t[-1]
        a = rng.uniform(-0.5, 0.5)
        s = s + a * s * (1.0 - s)  # monotone time warp (|a| < 1)
        # speed along the path: bell (minimum jerk) times a hesitation; u = its integral
        dip = 1.0 - rng.uniform(0.3, 0.8) * np.exp(-0.5 * ((s - rng.uniform(0.25, 0.75))
                                                          / rng.uniform(0.05, 0.12)) ** 2)
        speed = 30.0 * s**2 * (1.0 - s) ** 2 * dip
        u = np.r_[0.0, np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(s))]
        u /= u[-1]
        offset = rng.normal(0.0, 1.0, 3)
        offset *= start_spread * size * rng.uniform() ** (1 / 3) / np.linalg.norm(offset)
        axis = rng.normal(0.0, 1.0, 3)
        axis *= np.deg2rad(rng.uniform(0.0, 8.0)) / np.linalg.norm(axis)
        R = rodrigues(axis[None, :])[0]
        path = _curve(P, u) + (1.0 - u)[:, None] ** 2 * offset
        pos = rng.uniform(0.92, 1.08) * path @ R.T
        pos = pos + rng.normal(0.0, noise_mm, pos.shape)
        demos.append(Demonstration.from_arrays(t, pos * unit, source=f"{name}[{i}]"))
    return demos
