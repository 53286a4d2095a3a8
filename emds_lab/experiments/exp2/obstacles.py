"""Experiment 2 tasks: reaching through unknown, movable obstacles sensed by contact.

``avoid_over`` (Exp. 2a)
    Straight reaching along y; after a collision the learned h_s(time since contact) turns
    on the "go over" modulation. Fig. 12-like plot.
``navigate_angle`` (Exp. 2b)
    Two opposite lateral fields in a central region; h = 0.5 is the straight line; the
    learned h_s(time since contact, contact angle) sets the heading after a contact (the
    paper's detour; how far the hand actually leaves the line here is measured by the
    ``max_lateral_deviation`` metric, docs/results.md). Top-view plot.

Both tasks run their own :class:`~emds_lab.signals.contact.CollisionDetector` on the wrist
force (the same thresholds as the signals by default) for the metrics, so the metrics do not
depend on which s-source or h_s a condition selects. Per step they put into ``Step.extra``
(hence the MCAP ``LoopState.extra`` and the Trajectory): ``altitude`` (0 at the start height,
1 at ``z_safe``), ``progress`` (0 at the start, 1 at the target, along the path),
``collision`` (0/1), ``force`` (``|F|``, N), ``displacement`` (sum over objects of the
horizontal distance from their initial position, m), ``distance`` (to the target, m),
``object<i>_x``, ``object<i>_y`` (object positions, m).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from emds_lab.log import foxglove as fg
from emds_lab.signals.contact import CollisionDetector
from emds_lab.tasks.loop import LoopParts, Step, Trajectory
from emds_lab.tasks.robot import RobotTask
from emds_lab.types import GroundTruth

__all__ = ["AvoidOverTask", "NavigateAngleTask", "ObstacleTask", "obstacle_metrics"]


def obstacle_metrics(traj: Trajectory, target: np.ndarray, tolerance: float) -> dict[str, Any]:
    """The Exp. 2 metrics from a Trajectory (its ``extra`` as written by :class:`ObstacleTask`).

    Returns
    -------
    dict with ``reached`` (within ``tolerance`` of the target at some step), ``time_to_reach``
    (s, None if not reached), ``final_distance`` (m), ``n_collisions`` (onsets),
    ``displacement`` (final total obstacle displacement, m), ``max_displacement``,
    ``max_force`` (N), ``path_length`` (m), ``duration`` (s), ``max_lateral_deviation``
    (largest horizontal distance from the straight start-target line, m: the Exp. 2b
    detour) and ``max_altitude_gain`` (largest climb above the start, m: the Exp. 2a
    "over").
    """
    dist = np.linalg.norm(traj.x - np.asarray(target, dtype=float), axis=1)
    hit = np.flatnonzero(dist < tolerance)
    extra = traj.extra
    coll = np.nan_to_num(extra.get("collision", np.zeros(len(traj.t)))) > 0.5
    onsets = int(np.sum(coll[1:] & ~coll[:-1]) + (1 if coll.size and coll[0] else 0))
    disp = np.nan_to_num(extra.get("displacement", np.zeros(len(traj.t))))
    force = np.nan_to_num(extra.get("force", np.zeros(len(traj.t))))
    start, goal = traj.x[0, :2], np.asarray(target, dtype=float)[:2]
    axis = goal - start
    axis = axis / max(float(np.linalg.norm(axis)), 1e-12)
    rel = traj.x[:, :2] - start
    lateral = np.abs(rel[:, 0] * axis[1] - rel[:, 1] * axis[0])
    return {
        "reached": bool(hit.size > 0),
        "time_to_reach": float(traj.t[hit[0]]) if hit.size else None,
        "final_distance": float(dist[-1]),
        "n_collisions": onsets,
        "displacement": float(disp[-1]),
        "max_displacement": float(disp.max()),
        "max_force": float(force.max()),
        "path_length": float(np.linalg.norm(np.diff(traj.x, axis=0), axis=1).sum()),
        "duration": float(traj.t[-1]),
        "max_lateral_deviation": float(lateral.max()),
        "max_altitude_gain": float(np.max(traj.x[:, 2] - traj.x[0, 2])),
    }


class ObstacleTask(RobotTask):
    """Reach ``target`` from ``x0`` through obstacles; base of both Exp. 2 tasks.

    Parameters
    ----------
    name, duration, x0, path_every : see :class:`~emds_lab.tasks.robot.RobotTask`
    target : list of float, shape (3,)
        Where the probe tip must arrive (world frame).
    z_safe : float
        Altitude of the "over" flight (world z, m); normalises ``altitude``.
    reach_tolerance : float
        Reached when within this distance of the target (m). The paper gives no
        tolerance for Exp. 2; 2 cm is this project's choice.
    stop_after_reach : float or None
        End the run this long (s) after reaching; None runs the whole duration.
    fixed_h : float
        h used by ``condition=ignore`` (``${task.fixed_h}``): 0 for 2a, 0.5 for 2b.
    signal_dim : int
        Dimension of s (1 or 2), for the h_s models a condition selects.
    detector : dict
        :class:`CollisionDetector` keys for the metrics' detector.
    force_arrow_scale : float
        Length (m) per newton of the logged wrist-force arrow.
    plot : bool
        Draw the per-run plots (studies turn it off; ``emds-lab-replay --plot`` redraws).
    """

    def __init__(
        self,
        name: str,
        duration: float,
        target: list[float],
        x0: list[float],
        z_safe: float = 0.9,
        reach_tolerance: float = 0.02,
        stop_after_reach: float | None = 1.0,
        fixed_h: float = 0.0,
        signal_dim: int = 1,
        detector: dict | None = None,
        force_arrow_scale: float = 0.02,
        plot: bool = True,
        path_every: int = 1,
        **options: Any,
    ) -> None:
        super().__init__(name, duration, x0=x0, path_every=path_every, **options)
        self.target = np.asarray(target, dtype=float).reshape(3)
        if self.x0 is None or self.x0.shape != (3,):
            raise ValueError(f"task.x0 must be 3 numbers (the start), got {x0}")
        self.z_safe = float(z_safe)
        if not self.z_safe > self.x0[2]:
            raise ValueError(f"task.z_safe={z_safe} must be above the start height {self.x0[2]}")
        self.reach_tolerance = float(reach_tolerance)
        self.stop_after_reach = stop_after_reach
        self.fixed_h = float(fixed_h)
        self.signal_dim = int(signal_dim)
        self.detector_config = dict(detector or {})
        self.force_arrow_scale = float(force_arrow_scale)
        self.plot = bool(plot)
        path = self.target - self.x0
        self._u = np.array([path[0], path[1], 0.0]) / np.linalg.norm(path[:2])
        self._length = float(np.dot(path, self._u))
        self.detector = CollisionDetector(**self.detector_config)
        self._initial_xy: np.ndarray | None = None
        self._t_reached: float | None = None

    def build(self, cfg: DictConfig, rng: np.random.Generator) -> LoopParts:
        parts = super().build(cfg, rng)
        self.place_objects(parts.plant, rng)
        self.detector.reset()
        self._initial_xy = None
        self._t_reached = None
        return parts

    def place_objects(self, plant: Any, rng: np.random.Generator) -> None:
        """Hook to move objects after the world is built (default: keep the drawn layout)."""

    # --- per step ------------------------------------------------------------------------
    def on_step(self, step: Step, parts: LoopParts) -> None:
        obs = step.obs
        if obs.wrench is None:
            raise ValueError("Exp. 2 tasks need plant.plant.read_wrench: true")
        collision = self.detector.update(obs.t, obs.wrench[:3], obs.xdot)
        distance = float(np.linalg.norm(obs.x - self.target))
        if distance < self.reach_tolerance and self._t_reached is None:
            self._t_reached = obs.t
        step.extra.update(
            altitude=float((obs.x[2] - self.x0[2]) / (self.z_safe - self.x0[2])),
            progress=float(np.dot(obs.x - self.x0, self._u) / self._length),
            collision=float(collision),
            force=float(np.linalg.norm(obs.wrench[:3])),
            distance=distance,
        )

    def on_truth(self, step: Step, truth: GroundTruth, parts: LoopParts) -> None:
        """Obstacle displacement (m, summed over obstacles) and positions, from the truth."""
        poses = np.asarray(truth.object_poses)
        if self._initial_xy is None:
            self._initial_xy = poses[:, :2].copy()
        step.extra["displacement"] = float(
            np.linalg.norm(poses[:, :2] - self._initial_xy, axis=1).sum())
        for i, pose in enumerate(poses):
            step.extra[f"object{i}_x"], step.extra[f"object{i}_y"] = float(pose[0]), float(pose[1])

    def should_stop(self, step: Step) -> bool:
        return (
            self.stop_after_reach is not None
            and self._t_reached is not None
            and step.obs.t - self._t_reached >= float(self.stop_after_reach)
        )

    def log_scene(self, logger: Any, step: Step, parts: LoopParts) -> None:
        super().log_scene(logger, step, parts)
        wrench = step.obs.wrench
        if wrench is None:
            return
        force = np.asarray(wrench[:3], dtype=float)
        color = (1.0, 0.0, 1.0, 1.0) if self.detector.in_contact else (0.6, 0.6, 0.6, 0.6)
        logger.write(
            "/scene",
            "foxglove.SceneUpdate",
            fg.scene_update(
                [
                    fg.scene_entity(
                        step.obs.t,
                        "world",
                        "wrist_force",
                        lifetime=0.25,
                        arrows=[
                            fg.arrow(
                                step.obs.x, self.force_arrow_scale * force, color, 0.006, 0.015
                            )
                        ],
                    ),
                    fg.scene_entity(
                        step.obs.t,
                        "world",
                        "target",
                        spheres=[
                            fg.spheres(
                                [self.target], 2 * self.reach_tolerance, (0.1, 0.4, 1.0, 0.5)
                            )
                        ],
                    ),
                ]
            ),
            step.obs.t,
        )

    # --- results -------------------------------------------------------------------------
    def metrics(self, traj: Trajectory, parts: LoopParts | None = None) -> dict[str, Any]:
        return obstacle_metrics(traj, self.target, self.reach_tolerance)

    def plots(self, traj: Trajectory, out_dir: Path, cfg: DictConfig | None = None) -> list[Path]:
        from .plots import plot_time_series

        if not self.plot:
            return []
        return [plot_time_series(traj, Path(out_dir) / f"{self.name}_signals.png", self.name)]


class AvoidOverTask(ObstacleTask):
    """Exp. 2a: reach along y, go over obstacles after a collision (Fig. 12 plot)."""


class NavigateAngleTask(ObstacleTask):
    """Exp. 2b: reach between obstacles; heading after a contact from h_s(time, angle)."""

    def __init__(
        self,
        name: str,
        duration: float,
        target: list[float],
        x0: list[float],
        fixed_h: float = 0.5,
        signal_dim: int = 2,
        **options: Any,
    ) -> None:
        super().__init__(
            name, duration, target, x0, fixed_h=fixed_h, signal_dim=signal_dim, **options
        )

    def plots(self, traj: Trajectory, out_dir: Path, cfg: DictConfig | None = None) -> list[Path]:
        from .plots import plot_top_view

        if not self.plot:
            return []
        return super().plots(traj, out_dir, cfg) + [
            plot_top_view(
                traj, Path(out_dir) / f"{self.name}_top.png", self.x0, self.target, self.name
            )
        ]
