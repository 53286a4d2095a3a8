"""Kinematic rollouts of an EMDS: the paper's Fig. 1 examples (tasks fig1a ... fig1d)."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from emds_lab.log import foxglove as fg

from .base import Task, build_ds
from .loop import LoopParts, Step, Trajectory

log = logging.getLogger(__name__)


def time_to_converge(t: np.ndarray, dist: np.ndarray, tol: float) -> float | None:
    """First time after which the distance stays below ``tol`` (None if it never does)."""
    above = np.nonzero(~(dist < tol))[0]  # NaN counts as not converged
    if above.size == 0:
        return float(t[0])
    if above[-1] == dist.size - 1:
        return None
    return float(t[above[-1] + 1])


def detect_limit_cycle(
    t: np.ndarray, x: np.ndarray, attractor: np.ndarray, window: float, tol: float
) -> bool:
    """A closed orbit around the attractor in the last ``window`` seconds.

    True when, over the window, the distance to the attractor stays above ``10 tol``, varies
    by less than 10 % of its mean, and the state winds at least once around the attractor.
    Only meaningful for d = 2.
    """
    sel = t >= t[-1] - window
    rel = x[sel, :2] - attractor[sel, :2]
    r = np.linalg.norm(rel, axis=1)
    if r.size < 3 or r.min() <= 10 * tol:
        return False
    winding = np.abs(np.sum(np.diff(np.unwrap(np.arctan2(rel[:, 1], rel[:, 0])))))
    return bool((r.max() - r.min()) < 0.1 * r.mean() and winding >= 2 * np.pi)


class RolloutTask(Task):
    """Integrate ``xdot = M(x, s(t)) f(x)`` from ``x0`` on the kinematic plant.

    Parameters
    ----------
    name, duration : see :class:`~emds_lab.tasks.base.Task`
    x0 : list of float
        Initial state.
    tolerance : float
        Distance to the attractor counted as converged.
    limit_cycle_window : float
        Seconds at the end of the run examined for a closed orbit.
    plot : bool
        Draw the Fig. 1-style figure into the run directory.
    plot_extent : [xmin, xmax, ymin, ymax], optional
    """

    def __init__(
        self,
        name: str,
        duration: float,
        x0: list[float],
        tolerance: float = 1e-3,
        limit_cycle_window: float = 2.0,
        plot: bool = True,
        plot_extent: list[float] | None = None,
    ) -> None:
        super().__init__(name, duration)
        self.x0 = np.asarray(x0, dtype=float)
        self.tolerance = float(tolerance)
        self.limit_cycle_window = float(limit_cycle_window)
        self.plot = bool(plot)
        self.plot_extent = plot_extent
        self._last_logged = 0

    def initial_state(self) -> np.ndarray:
        return self.x0

    def log_scene(self, logger: Any, step: Step, parts: LoopParts) -> None:
        t, x, a = step.obs.t, step.obs.x, step.attractor
        p3 = lambda v: np.r_[v[:3], np.zeros(max(0, 3 - v.size))]  # noqa: E731
        logger.write(
            "/tf",
            "foxglove.FrameTransforms",
            fg.frame_transforms(
                [
                    fg.frame_transform(t, "world", "state", p3(x), (0, 0, 0, 1)),
                    fg.frame_transform(t, "world", "attractor", p3(a), (0, 0, 0, 1)),
                ]
            ),
            t,
        )
        hue = float(np.clip(step.s[0], 0.0, 1.0))
        logger.write(
            "/scene",
            "foxglove.SceneUpdate",
            fg.scene_update(
                [
                    fg.scene_entity(
                        t,
                        "world",
                        "state",
                        spheres=fg.spheres([p3(x)], 0.03, (hue, 0.2, 1 - hue, 1)),
                    ),
                ]
            ),
            t,
        )

    def metrics(self, traj: Trajectory, parts: LoopParts | None = None) -> dict[str, Any]:
        dist = np.linalg.norm(traj.x - traj.attractor, axis=1)
        t_conv = time_to_converge(traj.t, dist, self.tolerance)
        return {  # time_to_converge is None exactly when converged is False
            "final_distance": float(dist[-1]),
            "converged": t_conv is not None,
            "time_to_converge": t_conv,
            "path_length": float(np.sum(np.linalg.norm(np.diff(traj.x, axis=0), axis=1))),
            "limit_cycle": detect_limit_cycle(
                traj.t, traj.x, traj.attractor, self.limit_cycle_window, self.tolerance
            ),
            "duration": float(traj.t[-1]),
        }

    def plots(self, traj: Trajectory, out_dir: Path, cfg: DictConfig | None = None) -> list[Path]:
        """Fig. 1 layout for d = 2 (needs ``cfg`` for the field), a 3-D view for d = 3."""
        if not self.plot:
            return []
        from .plotting import plot_rollout_2d, plot_rollout_3d

        path, d = Path(out_dir) / f"{self.name}.png", traj.x.shape[1]
        if d == 2 and cfg is not None:
            return [plot_rollout_2d(traj, build_ds(cfg), path, self.name, self.plot_extent)]
        if d == 3:
            return [plot_rollout_3d(traj, path, self.name)]
        log.warning("%s: no figure for a %d-D rollout%s", self.name, d,
                    "" if d != 2 else " without its config (the field needs it)")
        return []

    def animate(self, traj: Trajectory, path: Path, cfg: DictConfig | None = None) -> Path:
        """The path over the field (:func:`~emds_lab.tasks.animate.animate_rollout`)."""
        from .animate import animate_rollout
        ds = build_ds(cfg) if cfg is not None and traj.x.shape[1] == 2 else None
        return animate_rollout(traj, path, ds, self.name, self.plot_extent)
