"""Teaching h_s for Experiment 2: a scripted teacher's slider, or a kinesthetic demonstrator.

Both run the Exp. 2 task with h set at every step by a scripted person (or the PyBullet GUI
slider when ``world.gui=true``) instead of h_s(s):

``mode: teacher``
    the (s, h) pairs of the slider are the samples (paper V-A.1);
``mode: demonstrator``
    only the motion is kept: h is recovered at each step from the measured velocity with
    the eq. 6 line search (:func:`emds_lab.learning.estimate_activation`, paper V-A.2), and
    the samples are (s, h_estimated). The true h is logged as ``extra.h_teacher`` so the
    recovery error is a metric.

The run writes ``<task name>_samples.npz`` (arrays ``s``, ``h``) and a Fig. 9 / Fig. 15
plot of the GP fitted on them.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from emds_lab.learning import (
    estimate_activation,
    fit_activation_from_samples,
    plot_activation,
    save_activation_samples,
)
from emds_lab.signals.contact import contact_angle
from emds_lab.tasks.base import build_ds
from emds_lab.tasks.loop import LoopParts, Step, Trajectory
from emds_lab.types import GroundTruth

from .obstacles import AvoidOverTask

log = logging.getLogger(__name__)

__all__ = ["AngleTeacher", "AvoidOverTeacher", "SliderActivation", "TeachAvoidOverTask",
           "TeachNavigateAngleTask", "samples_from_trajectory"]


class SliderActivation:
    """h_s(s) = ``value`` whatever s: the slider the teacher (or the script) moves."""

    def __init__(self, input_dim: int = 1, value: float = 0.0) -> None:
        self.input_dim = int(input_dim)
        self.value = float(value)

    def __call__(self, s: np.ndarray | float) -> np.ndarray | float:
        S = np.asarray(s, dtype=float)
        if S.ndim == 2:
            return np.full(S.shape[0], self.value)
        return self.value


@dataclass
class AvoidOverTeacher:
    """Scripted Exp. 2a teacher: full avoidance from a collision until the probe has passed
    the obstacle it hit, then the slider back to 0.

    Parameters
    ----------
    clearance : float
        Past the hit obstacle's centre plus ``obstacle_radius`` by this much (m, along the
        path) before letting go.
    obstacle_radius : float
        Horizontal half-extent assumed for every obstacle (m).
    rise_time, fall_time : float
        Seconds for the slider to travel 0 -> 1 and 1 -> 0.
    noise_std : float
        Std of the hand's jitter on the slider (clipped to [0, 1]).
    """

    clearance: float = 0.06
    obstacle_radius: float = 0.09
    rise_time: float = 0.2
    fall_time: float = 1.5
    noise_std: float = 0.02

    def reset(self) -> None:
        self.value, self._release = 0.0, None

    def update(self, dt: float, onset: bool, progress: float, obstacle_progress: np.ndarray,
               rng: np.random.Generator, **_: Any) -> float:
        """The slider value after one step of ``dt`` seconds.

        ``progress`` is the probe's distance along the path (m); ``obstacle_progress`` the
        obstacles' (m), shape (n_objects,).
        """
        if onset:
            nearest = obstacle_progress[np.argmin(np.abs(obstacle_progress - progress))]
            self._release = float(nearest) + self.obstacle_radius + self.clearance
        target = 1.0 if (self._release is not None and progress < self._release) else 0.0
        rate = 1.0 / (self.rise_time if target > self.value else self.fall_time)
        self.value += float(np.clip(target - self.value, -rate * dt, rate * dt))
        noisy = self.value + self.noise_std * rng.standard_normal() if self.noise_std else \
            self.value
        return float(np.clip(noisy, 0.0, 1.0))


@dataclass
class AngleTeacher:
    """Scripted Exp. 2b demonstrator: after a collision with true angle a (no offset: the
    person sees the geometry), ``h = 0.5 - 0.5 tanh(a / sharpness) cos(a)`` (obstacle on
    the left -> detour to the right, small angles -> extreme h), held for ``hold`` seconds
    then back to 0.5 over ``fall_time`` (smoothstep)."""

    hold: float = 2.0
    fall_time: float = 2.5
    sharpness: float = 0.12
    noise_std: float = 0.0

    def reset(self) -> None:
        self.value, self._peak, self._t_onset, self._t = 0.5, 0.5, None, 0.0

    def update(self, dt: float, onset: bool, angle: float | None,
               rng: np.random.Generator, **_: Any) -> float:
        self._t += dt
        if onset and angle is not None:
            self._peak = 0.5 - 0.5 * np.tanh(angle / self.sharpness) * np.cos(angle)
            self._t_onset = self._t
        if self._t_onset is None:
            self.value = 0.5
        else:
            q = np.clip((self._t - self._t_onset - self.hold) / self.fall_time, 0.0, 1.0)
            w = 1.0 - q * q * (3.0 - 2.0 * q)
            self.value = 0.5 + (self._peak - 0.5) * w
        noisy = self.value + self.noise_std * rng.standard_normal() if self.noise_std else \
            self.value
        return float(np.clip(noisy, 0.0, 1.0))


TEACHERS = {"avoid_over": AvoidOverTeacher, "navigate_angle": AngleTeacher}


def _param_names(teacher: type) -> list[str]:
    return [f.name for f in dataclasses.fields(teacher)]
MODES = ("teacher", "demonstrator")


def samples_from_trajectory(traj: Trajectory, mode: str, ds: Any = None, every: int = 5,
                            before_first: float = 100.0) -> tuple[np.ndarray, np.ndarray]:
    """The (s, h) samples of a teaching run (module docstring); points before the first
    collision (s[:, 0] >= ``before_first``) are left out.

    Returns
    -------
    S : array, shape (n, m)
    H : array, shape (n,)
    """
    keep = np.flatnonzero(traj.s[:, 0] < before_first)[:: max(1, int(every))]
    if mode == "teacher":
        return traj.s[keep], traj.h[keep]
    est = estimate_activation(ds, traj.x[keep], traj.xdot[keep])
    log.info("eq. 6 estimates: %s", est.counts())
    return traj.s[keep][est.valid], est.h[est.valid]


class TeachAvoidOverTask(AvoidOverTask):
    """Exp. 2a with the scripted teacher or demonstrator holding h.

    Parameters
    ----------
    teacher : dict
        ``kind`` (avoid_over | navigate_angle), ``mode`` (teacher | demonstrator), ``params``
        (keys of :class:`AvoidOverTeacher` or :class:`AngleTeacher`).
    sample_every : int
        Keep every this many steps as a sample.
    object_poses : list of (x, y, yaw), optional
        Place the objects there instead of the seeded layout.
    demo_offset : float, optional
        Put object 0 on the path at ``demo_progress`` of its length, ``demo_offset`` (m) to
        the left of it (negative: right): the collision angle of a demonstration.
    gp : dict
        Hyper-parameters of the GP fitted for the plot (and the metric ``gp_rmse``).
    """

    def __init__(self, name: str, duration: float, target: list[float], x0: list[float],
                 teacher: dict | None = None, sample_every: int = 5,
                 object_poses: list[list[float]] | None = None, demo_offset: float | None = None,
                 demo_progress: float = 0.45, gp: dict | None = None, **options: Any) -> None:
        super().__init__(name, duration, target, x0, **options)
        teacher = dict(teacher or {})
        kind, self.mode = teacher.get("kind", "avoid_over"), teacher.get("mode", "teacher")
        if kind not in TEACHERS or self.mode not in MODES:
            raise ValueError(f"task.teacher: kind must be one of {sorted(TEACHERS)} and mode one "
                             f"of {list(MODES)}, got {kind!r}, {self.mode!r}")
        params, known = dict(teacher.get("params") or {}), _param_names(TEACHERS[kind])
        if set(params) - set(known):
            raise ValueError(f"task.teacher.params: expected keys of the {kind} teacher "
                             f"({', '.join(known)}), got {sorted(set(params) - set(known))}")
        self.teacher = TEACHERS[kind](**params)
        self.sample_every = int(sample_every)
        self.object_poses = object_poses
        self.demo_offset, self.demo_progress = demo_offset, float(demo_progress)
        self.gp = {"length_scale": 0.8, "noise_std": 0.1, **dict(gp or {})}
        self._gui_slider: int | None = None

    def build(self, cfg: DictConfig, rng: np.random.Generator) -> LoopParts:
        parts = super().build(cfg, rng)
        self.slider = SliderActivation(self.signal_dim, self.fixed_h)
        parts.ds.activation = self.slider
        self._rng = rng
        self.teacher.reset()
        self._client = parts.plant.world.client_id
        if parts.plant.world.config.gui:
            import pybullet as p

            self._gui_slider = p.addUserDebugParameter("h (teacher)", 0.0, 1.0, self.fixed_h,
                                                       physicsClientId=self._client)
        return parts

    def place_objects(self, plant: Any, rng: np.random.Generator) -> None:
        for i, pose in enumerate(self.object_poses or []):
            plant.world.set_object_pose(i, pose)
        if self.demo_offset is not None:
            lateral = np.cross([0.0, 0.0, 1.0], self._u)  # left of the direction of travel
            xy = self.x0 + self._u * self.demo_progress * self._length + lateral * self.demo_offset
            plant.world.set_object_pose(0, [xy[0], xy[1], 0.0])

    def on_truth(self, step: Step, truth: GroundTruth, parts: LoopParts) -> None:
        """The scripted teacher sets h; it knows where the obstacles truly are."""
        super().on_truth(step, truth, parts)
        det, obs = self.detector, step.obs
        poses = np.asarray(truth.object_poses)
        angle = None
        if det.onset and det.onset_velocity is not None:
            angle = contact_angle(det.onset_force, det.onset_velocity)
        h = self.teacher.update(
            dt=parts.plant.dt, onset=det.onset, rng=self._rng, angle=angle,
            progress=float(np.dot(obs.x - self.x0, self._u)),
            obstacle_progress=(poses[:, :2] - self.x0[:2]) @ self._u[:2])
        if self._gui_slider is not None:
            import pybullet as p

            h = float(p.readUserDebugParameter(self._gui_slider, physicsClientId=self._client))
        self.slider.value = h
        step.extra["h_teacher"] = h

    def _samples(self, traj: Trajectory, ds: Any) -> tuple[np.ndarray, np.ndarray]:
        return samples_from_trajectory(traj, self.mode, ds, self.sample_every)

    def metrics(self, traj: Trajectory, parts: LoopParts | None = None) -> dict[str, Any]:
        out = super().metrics(traj, parts)
        S, H = self._samples(traj, parts.ds if parts is not None else None)
        out["n_samples"] = int(H.size)
        if self.mode == "demonstrator" and parts is not None:
            keep = np.flatnonzero(traj.s[:, 0] < 100.0)
            est = estimate_activation(parts.ds, traj.x[keep], traj.xdot[keep])
            err = np.abs(est.h[est.valid] - traj.extra["h_teacher"][keep][est.valid])
            out["eq6_valid_fraction"] = float(est.valid.mean()) if keep.size else 0.0
            out["eq6_mean_abs_error"] = float(err.mean()) if err.size else None
        return out

    def plots(self, traj: Trajectory, out_dir: Path, cfg: DictConfig | None = None) -> list[Path]:
        from matplotlib.figure import Figure  # no pyplot: no global backend or figure state

        out = super().plots(traj, out_dir, cfg)
        ds = build_ds(cfg) if (cfg is not None and self.mode == "demonstrator") else None
        if self.mode == "demonstrator" and ds is None:
            return out
        S, H = self._samples(traj, ds)
        if H.size < 3:
            log.warning("%s: only %d samples (no collision?); no samples file", self.name, H.size)
            return out
        path = save_activation_samples(Path(out_dir) / f"{self.name}_samples.npz", S, H)
        model = fit_activation_from_samples(S, H, prior_mean=self.fixed_h, **self.gp)
        fig = Figure(figsize=(6, 4))
        ax = fig.add_subplot()
        plot_activation(ax, model, (S, H))
        if self.signal_dim == 1:
            ax.set_xlabel("s: time since contact [s]")
            ax.set_ylabel("$h_s$ [-]")
        else:  # 2-D signal: h_s as a colour map (its colorbar drawn by plot_activation)
            ax.set_xlabel("$s_0$: time since contact [s]")
            ax.set_ylabel("$s_1$: contact angle [rad]")
        ax.set_title(f"{self.name}: h_s(s) from {self.mode} ({H.size} samples)")
        fig.tight_layout()
        fig.savefig(Path(out_dir) / f"{self.name}_hs.png", dpi=110)
        return out + [path, Path(out_dir) / f"{self.name}_hs.png"]


class TeachNavigateAngleTask(TeachAvoidOverTask):
    """Exp. 2b demonstrations (angle teacher); plots like :class:`NavigateAngleTask`."""

    def __init__(self, name: str, duration: float, target: list[float], x0: list[float],
                 fixed_h: float = 0.5, signal_dim: int = 2, **options: Any) -> None:
        options.setdefault("teacher", {"kind": "navigate_angle", "mode": "demonstrator"})
        super().__init__(name, duration, target, x0, fixed_h=fixed_h, signal_dim=signal_dim,
                         **options)

    def plots(self, traj: Trajectory, out_dir: Path, cfg: DictConfig | None = None) -> list[Path]:
        from .plots import plot_top_view

        return super().plots(traj, out_dir, cfg) + [
            plot_top_view(traj, Path(out_dir) / f"{self.name}_top.png", self.x0, self.target,
                          self.name)]

