"""A kinesthetic-style demonstrator: a person guiding the arm along a path of waypoints.

Not the EMDS: the motion comes from a waypoint path and human-like timing, and the plant
(the real PyBullet arm under its passive DS controller) is what is measured. The
demonstrator's hand follows each segment with a minimum-jerk profile (Flash & Hogan 1985)
at a speed drawn per segment around ``speed`` (people do not hold one speed), plus a slow
tremor (an AR(1) velocity noise) and a pull back towards the planned path (the hand
corrects its drift). Eq. 6 then has to recover h from velocities the EMDS never produced.

:func:`lateral_detour_path` is a person's plan for Exp. 2b: straight, a detour of a chosen
heading round an obstacle, back to the straight line. ``intended_h`` says which h of the
Exp. 2b field (heading ``-alpha + 2 alpha h`` from the straight line) each planned heading
means, so the recovered h has a ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class DemonstratorConfig:
    """How the person moves.

    Attributes
    ----------
    speed : float
        Mean hand speed along a segment (m/s).
    speed_jitter : float
        Relative std of each segment's mean speed.
    tremor_std : float
        Stationary std of the tremor velocity (m/s, per axis, horizontal).
    tremor_time : float
        Correlation time of the tremor (s).
    correction_gain : float
        Pull back to the planned position (1/s).
    """

    speed: float = 0.05
    speed_jitter: float = 0.15
    tremor_std: float = 0.004
    tremor_time: float = 0.3
    correction_gain: float = 2.0


def min_jerk_profile(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity fractions of a minimum-jerk move at normalised time tau in
    [0, 1]: ``10 tau^3 - 15 tau^4 + 6 tau^5`` and its derivative (per unit duration)."""
    tau = np.clip(tau, 0.0, 1.0)
    return (10 * tau**3 - 15 * tau**4 + 6 * tau**5,
            30 * tau**2 - 60 * tau**3 + 30 * tau**4)


class WaypointDemonstrator:
    """The person's planned hand path and velocity over time.

    Parameters
    ----------
    waypoints : array, shape (k, 3)
        The path (world frame, m); the first is the start.
    config : DemonstratorConfig
    rng : numpy.random.Generator
        Segment speeds and tremor.
    """

    def __init__(self, waypoints: np.ndarray, config: DemonstratorConfig,
                 rng: np.random.Generator) -> None:
        self.waypoints = np.asarray(waypoints, dtype=float)
        if self.waypoints.ndim != 2 or self.waypoints.shape[0] < 2:
            raise ValueError(f"waypoints must have shape (k >= 2, 3), got {self.waypoints.shape}")
        self.config, self.rng = config, rng
        lengths = np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1)
        speeds = config.speed * np.clip(1.0 + config.speed_jitter
                                        * rng.standard_normal(len(lengths)), 0.5, 1.5)
        # a min-jerk segment's mean speed is length / duration
        self.durations = lengths / speeds
        self.starts = np.concatenate([[0.0], np.cumsum(self.durations)])
        self.duration = float(self.starts[-1])
        self._tremor = np.zeros(3)

    def plan(self, t: float) -> tuple[np.ndarray, np.ndarray, int]:
        """Planned position (3,), velocity (3,) and segment index at time t."""
        k = int(np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0,
                        len(self.durations) - 1))
        a, b = self.waypoints[k], self.waypoints[k + 1]
        tau = (t - self.starts[k]) / self.durations[k]
        pos, vel = min_jerk_profile(np.asarray(tau))
        return a + pos * (b - a), vel * (b - a) / self.durations[k], k

    def command(self, t: float, dt: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The velocity the hand imposes at time t from the measured position x, and the
        planned (intended) velocity; both shape (3,)."""
        c = self.config
        target, vel, _ = self.plan(t)
        a = np.exp(-dt / c.tremor_time) if c.tremor_time > 0 else 0.0
        noise = c.tremor_std * np.sqrt(1.0 - a * a) * self.rng.standard_normal(3)
        noise[2] = 0.0
        self._tremor = a * self._tremor + noise
        return vel + c.correction_gain * (target - x) + self._tremor, vel


def lateral_detour_path(start: np.ndarray, goal: np.ndarray, detour_from: float,
                        detour_to: float, heading: float) -> np.ndarray:
    """Waypoints from ``start`` to ``goal``: straight up to ``detour_from`` (fraction of the
    way), then at ``heading`` (rad, from the straight line, positive to the left) up to
    ``detour_to``, back at ``-heading`` to the line, then straight on. Shape (5, 3)."""
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    axis = goal - start
    length = float(np.linalg.norm(axis[:2]))
    u = axis / np.linalg.norm(axis)
    left = np.array([-u[1], u[0], 0.0])
    run = 0.5 * (detour_to - detour_from) * length
    side = run * np.tan(heading)
    p1 = start + u * detour_from * length
    p2 = p1 + u * run + left * side
    p3 = p2 + u * run - left * side
    return np.array([start, p1, p2, p3, goal])


def intended_h(velocity: np.ndarray, axis: np.ndarray, alpha: float) -> np.ndarray:
    """The Exp. 2b h a heading means: ``(theta + alpha) / (2 alpha)`` with theta the angle
    of ``velocity`` (n, 3) from ``axis`` (3,) seen from above, clipped to [0, 1]."""
    u = np.asarray(axis, dtype=float)[:2] / np.linalg.norm(np.asarray(axis, dtype=float)[:2])
    v = np.asarray(velocity, dtype=float)[:, :2]
    theta = np.arctan2(u[0] * v[:, 1] - u[1] * v[:, 0], v @ u)
    return np.clip((theta + alpha) / (2.0 * alpha), 0.0, 1.0)


def demonstrate(plant, demonstrator: WaypointDemonstrator, settle: float = 0.5):
    """Drive ``plant`` with the demonstrator's hand; the measured motion.

    Parameters
    ----------
    plant : PyBulletPlant
        Reset at the first waypoint first.
    demonstrator : WaypointDemonstrator
    settle : float
        Seconds held still at the goal after the path.

    Returns
    -------
    t : array, shape (T,)
    X, Xdot : array, shape (T, 3)
        Measured grasp-point positions and velocities.
    V_plan : array, shape (T, 3)
        The planned velocity at each step.
    """
    obs = plant.reset(demonstrator.waypoints[0])
    t, X, Xdot, V = [], [], [], []
    n = int(np.ceil((demonstrator.duration + settle) / plant.dt))
    for _ in range(n):
        cmd, plan = demonstrator.command(obs.t, plant.dt, np.asarray(obs.x))
        t.append(obs.t)
        X.append(np.asarray(obs.x, dtype=float))
        Xdot.append(np.asarray(obs.xdot, dtype=float))
        V.append(plan)
        plant.command(cmd)
        plant.step()
        obs = plant.observe()
    return np.array(t), np.array(X), np.array(Xdot), np.array(V)


def detour_heading(rng: np.random.Generator) -> float:
    """A detour heading (rad) as the results page draws one per seed: 0.15 to 0.45 rad
    from the straight line, to either side."""
    return float(rng.uniform(0.15, 0.45) * rng.choice([-1.0, 1.0]))


def eq6_on_demonstration(plant, ds, x0: np.ndarray, goal: np.ndarray, center: np.ndarray,
                         inner_radius: float, alpha: float, heading: float,
                         rng: np.random.Generator, config: DemonstratorConfig | None = None,
                         every: int = 5) -> dict[str, float]:
    """One Exp. 2b kinesthetic demonstration (:func:`lateral_detour_path` at ``heading``)
    through ``plant``, and eq. 6 on its measured motion.

    The points judged are those inside the region where the lateral fields are fully
    active (within ``inner_radius`` of ``center``, horizontally) while the hand moves
    (planned speed > 1 cm/s), every ``every``-th step. Returns ``n_points``,
    ``n_usable`` and ``usable_fraction`` (eq. 6 gave an h), the recovered h's
    ``median_error``, ``mean_error`` and ``p90_error`` against :func:`intended_h`,
    ``baseline_median_error`` (that of the best constant guess, the median intended h, on
    the same points), ``side_agreement`` (of the usable points whose intended h is more
    than 0.1 from the straight line's 0.5, the fraction whose recovered h lies on the same
    side: the detour's direction) and the skip counts (``skipped_<reason>``).
    """
    from emds_lab.learning import estimate_activation

    demo = WaypointDemonstrator(lateral_detour_path(x0, goal, 0.38, 0.62, heading),
                                config or DemonstratorConfig(), rng)
    _, X, Xdot, V = demonstrate(plant, demo)
    inside = np.linalg.norm(X[:, :2] - np.asarray(center)[:2], axis=1) < inner_radius
    moving = np.linalg.norm(V[:, :2], axis=1) > 0.01
    idx = np.flatnonzero(inside & moving)[:: max(1, int(every))]
    est = estimate_activation(ds, X[idx], Xdot[idx])
    truth = intended_h(V[idx], np.asarray(goal) - np.asarray(x0), alpha)
    h, truth = est.h[est.valid], truth[est.valid]
    err = np.abs(h - truth)
    off = np.abs(truth - 0.5) > 0.1
    out = {"heading": float(heading), "n_points": int(idx.size),
           "n_usable": int(err.size),
           "usable_fraction": float(est.valid.mean()) if idx.size else 0.0,
           "median_error": float(np.median(err)) if err.size else float("nan"),
           "mean_error": float(err.mean()) if err.size else float("nan"),
           "p90_error": float(np.percentile(err, 90)) if err.size else float("nan"),
           "baseline_median_error": float(np.median(np.abs(truth - np.median(truth))))
           if err.size else float("nan"),
           "side_agreement": float(np.mean(np.sign(h[off] - 0.5) == np.sign(truth[off] - 0.5)))
           if off.any() else float("nan")}
    out.update({f"skipped_{k}": int(v) for k, v in est.counts().items() if k != "ok"})
    return out
