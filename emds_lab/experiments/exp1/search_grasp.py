"""Experiment 1 (paper section IV): blind search-and-grasp by touch.

The hand cannot see the object. A particle filter over the object's planar pose fuses
the tactile contacts; its uncertainty is the external signal s (``pf_covariance``). The
attractor follows the particles' weighted mean (plus the grasp height); the original
dynamics reach straight for it (touching, hence localising, the object), the modulated
dynamics approach it from above for the grasp (:class:`emds_lab.ds.approach.ApproachFromAboveMap`).
EMDS blends them with the learned ``h_s(s)``; LMDS keeps ``h = 1``.

Per step the task records in ``Step.extra`` (so metrics and Fig. 7 come from the
Trajectory alone): ``altitude`` (grasp point above the table, m), ``estimate_error``
(filter mean to true position, m, horizontal), ``reach_distance`` (grasp point to the
object's position, m, horizontal), ``reach_distance_3d`` (grasp point to the object's
grasp point: its position at the grasp height, m), ``contact_links``, ``finger_contacts``
(fingers with a sensed contact), ``finger_closure``, ``filter_updated``,
``filter_update_s``, ``wrist_yaw`` (the commanded turn of the wrist, rad), ``lifting``
(1 while the un-blocking rule has the attractor raised) and, for an object with a grasp
line, ``grasp_line_error`` (rad, the angle from the hand's closing line to the object's
true grasp line, modulo their symmetries) and ``estimate_error_on_line`` (m, the part of
``estimate_error`` along that line: what a grasp's contacts measure; the rest lies across
it, along the drill's body). For the top view (Fig. 6): ``estimate_x``, ``estimate_y``,
``estimate_yaw`` (the filter mean, m and rad), ``object_x``, ``object_y``, ``object_yaw``
(the true pose, from the ground truth) and ``contact_x``, ``contact_y`` (the centroid of
the contacts above the table margin, m; NaN without one). The particle clouds logged on
:data:`PARTICLES_TOPIC` are kept in ``Trajectory.clouds`` as well.

Two behaviours of the hand serve the grasp. The wrist turns the hand so that its fingers
close across the object's grasp line (:mod:`.wrist`; objects declare the line in
``conf/object/*.yaml``, ``grasp_yaw`` and ``grasp_period``; round ones declare none and
the wrist never turns): by ``h * concentration * ramp(distance)``, so not while searching.
A hand blocked against the object is lifted and comes down again (:mod:`.unblock`).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from emds_lab.estimation import ParticleFilter, ParticleFilterConfig
from emds_lab.log import foxglove as fg
from emds_lab.sim.clone import CloneConfig, CloneWorld
from emds_lab.sim.clone_field import measurement_model
from emds_lab.tasks.base import build_component
from emds_lab.tasks.loop import LoopParts, Step, Trajectory
from emds_lab.tasks.robot import RobotTask
from emds_lab.types import GroundTruth
from emds_lab.vec import norm

from .metrics import grasp_holds, trial_metrics
from .plots import PARTICLES_TOPIC
from .schemas import TABLE_MARGIN
from .unblock import LiftWhenBlocked
from .wrist import HAND_PERIOD, axial_mean, nearest_wrist_yaw, turn_weight, wrap

log = logging.getLogger(__name__)

FINGERS = ("thumb", "index", "middle")


def particle_filter(plant: Any, rng: np.random.Generator, clone: dict | None = None,
                    table_margin: float | None = TABLE_MARGIN, measurement: str = "field",
                    **config: Any) -> ParticleFilter:
    """The particle filter over the first object's (x, y, yaw), with a cloned world.

    Parameters
    ----------
    plant : PyBulletPlant
        Gives the object's shape, the table height and the robot base for the clone.
    rng : numpy.random.Generator
    clone : dict, optional
        :class:`~emds_lab.sim.clone.CloneConfig` keys.
    table_margin : float, optional
        Contacts lower than this above the table top (m) are ignored (the table, not the
        object); None keeps them. Sets ``ignore_contacts_below_z``.
    measurement : {"field", "live"}
        ``live``: one ``getClosestPoints`` query of the clone per particle;
        ``field``: the clone's distance field (:mod:`emds_lab.sim.clone_field`).
    **config
        :class:`~emds_lab.estimation.ParticleFilterConfig` keys (lists become tuples).
    """
    wcfg = plant.world.config
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in config.items()}
    if table_margin is not None:
        values["ignore_contacts_below_z"] = wcfg.table_height + float(table_margin)
    pf_config = ParticleFilterConfig(**values)
    clone_world = CloneWorld(plant.world.object_specs[0], wcfg.table_height,
                             end_effector=wcfg.end_effector,
                             base_position=(*wcfg.robot_base, wcfg.table_height),
                             base_yaw=wcfg.robot_base_yaw, config=CloneConfig(**(clone or {})))
    return ParticleFilter(pf_config, measurement_model(clone_world, measurement), rng)


def seek_mode(points: np.ndarray, weights: np.ndarray, start: np.ndarray, bandwidth: float,
              iterations: int = 10) -> np.ndarray:
    """A local mode of a weighted particle set by mean shift (Gaussian kernel) from ``start``.

    Parameters
    ----------
    points : array, shape (n, 2)
    weights : array, shape (n,)
    start : array, shape (2,)
    bandwidth : float
        Kernel standard deviation (m).
    iterations : int

    Returns
    -------
    mode : array, shape (2,)
        The weighted mean instead if no particle lies within reach of the kernel.
    """
    centre = np.asarray(start, dtype=float).copy()
    for _ in range(iterations):
        d2 = np.sum((points - centre) ** 2, axis=1)
        k = weights * np.exp(-0.5 * d2 / bandwidth**2)
        total = float(k.sum())
        if total < 1e-12 * max(float(weights.sum()), 1e-300):
            return weights @ points / weights.sum()
        new = k @ points / total
        if np.linalg.norm(new - centre) < 1e-5:
            return new
        centre = new
    return centre


class LastValueActivation:
    """Wraps an activation and reuses its last value while s is unchanged.

    s comes from the filter's belief, which changes only at a measurement update (a few
    times per second), while the loop asks for h_s(s) every step (100 Hz): this skips the
    repeated GP predictions (identical results).
    """

    def __init__(self, activation: Any) -> None:
        self.activation = activation
        self.input_dim = getattr(activation, "input_dim", 1)
        self._last: tuple[bytes, Any] | None = None

    def __call__(self, s: np.ndarray | float) -> np.ndarray | float:
        key = np.asarray(s, dtype=float).tobytes()
        if self._last is None or self._last[0] != key:
            self._last = (key, self.activation(s))
        return self._last[1]


class SearchGraspTask(RobotTask):
    """Search the object by touch, then grasp it from above.

    Parameters
    ----------
    name, duration, x0, path_every : see :class:`~emds_lab.tasks.robot.RobotTask`
    grasp_height : float, optional
        Height of the grasp point above the table at the attractor (m); default the
        object's height minus ``grasp_depth``.
    grasp_depth : float
        How far below the object's top the hand grasps (m) when ``grasp_height`` is None.
    tolerance : float
        The 1.5 cm of the paper (m): estimated when the filter mean stays this close to
        the true position (horizontally), reached when the grasp point is this close to
        the object's grasp point (3-D); see :func:`trial_metrics`.
    finger_gate : float
        The fingers close towards the attractor only while h >= this (0, the default:
        always, the arm-hand coupling of the sim; an object that slid into the open hand
        during the search is then felt and grasped).
    stop_after_grasp : float, optional
        End the trial this many seconds after the grasp first holds (None: run on).
    particles_every : int
        Log the particle cloud every this many scene logs.
    plot : bool
        Draw Figs. 6 and 7 into the run directory (``emds-lab-replay --plot`` can redraw them).
    estimate : {"mode", "mean"}
        Where the attractor goes: the particles' weighted ``mean``, or the local ``mode``
        found by mean shift from the previous attractor (:func:`seek_mode`). The mean of
        particles left around a spot the hand has searched empty is that spot itself (the
        hand then waits in the hole it dug); the mode moves on to the nearest remaining
        density, so the search goes on. Both equal once the filter has converged.
    mode_bandwidth : float
        Kernel std of the mean shift (m).
    wrist_near, wrist_far : float
        The wrist turns fully to the estimated grasp line within ``wrist_near`` of the
        attractor (horizontally, m) and not at all beyond ``wrist_far``
        (:func:`~emds_lab.experiments.exp1.wrist.turn_weight`).
    unblock : dict, optional
        ``enabled`` (bool) and the keys of
        :class:`~emds_lab.experiments.exp1.unblock.LiftWhenBlocked` but ``tolerance``
        (``tolerance`` above is used).
    """

    def __init__(self, name: str, duration: float, x0: list[float] | None = None,
                 path_every: int = 1, grasp_height: float | None = None,
                 grasp_depth: float = 0.03, tolerance: float = 0.015,
                 finger_gate: float = 0.0, stop_after_grasp: float | None = None,
                 particles_every: int = 1, plot: bool = True, estimate: str = "mode",
                 mode_bandwidth: float = 0.03, wrist_near: float = 0.05,
                 wrist_far: float = 0.15, unblock: dict[str, Any] | None = None,
                 **options: Any) -> None:
        super().__init__(name, duration, x0=x0, path_every=path_every, **options)
        self.grasp_height = grasp_height
        self.grasp_depth = float(grasp_depth)
        self.tolerance = float(tolerance)
        self.finger_gate = float(finger_gate)
        self.stop_after_grasp = stop_after_grasp
        self.particles_every = max(1, int(particles_every))
        self.plot = bool(plot)
        if estimate not in ("mode", "mean"):
            raise ValueError(f"task.estimate={estimate!r}; expected 'mode' or 'mean'")
        if not mode_bandwidth > 0.0:
            raise ValueError(f"task.mode_bandwidth must be > 0 (m), got {mode_bandwidth!r}")
        self.estimate = estimate
        self.mode_bandwidth = float(mode_bandwidth)
        if not 0.0 <= wrist_near < wrist_far:
            raise ValueError(f"task.wrist_near ({wrist_near!r}) must be >= 0 and < "
                             f"task.wrist_far ({wrist_far!r}) (m)")
        self.wrist_near, self.wrist_far = float(wrist_near), float(wrist_far)
        options_unblock = dict(unblock or {})
        enabled = bool(options_unblock.pop("enabled", True))
        self._unblock = LiftWhenBlocked(**options_unblock, tolerance=self.tolerance) \
            if enabled else None
        self._grasp_line: tuple[float, float] | None = None  # (grasp_yaw, grasp_period)
        self._line_estimate = (0.0, 0.0)  # (world yaw of the grasp line, concentration)
        self._closing_line = 0.0  # world yaw of the hand's closing line, measured
        self._target_xy: np.ndarray | None = None
        self._table = 0.0
        self._grasp_z = 0.0
        self._grasp_since: float | None = None
        self._timings: list[dict] = []
        self._n_scene = 0
        self._clouds: list[tuple[float, np.ndarray]] = []

    # --- assembly ------------------------------------------------------------------------
    def execute(self, cfg: DictConfig, rng: np.random.Generator,
                observers: list[Any]) -> tuple[dict[str, Any], Trajectory | None]:
        """Run the trial with one BLAS thread: the GP fit on ~1000 teacher samples takes
        0.1 s so, and 3 s with the default threads fighting over 2 shared cores."""
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1):
            metrics, traj = super().execute(cfg, rng, observers)
        if traj is not None:
            traj.clouds[PARTICLES_TOPIC] = self._clouds
        return metrics, traj

    def build(self, cfg: DictConfig, rng: np.random.Generator) -> LoopParts:
        parts = super().build(cfg, rng)
        wcfg = parts.plant.world.config
        self._table = float(wcfg.table_height)
        height = self.grasp_height
        if height is None:
            height = self._object_specs[0].height() - self.grasp_depth
        self._grasp_z = self._table + float(height)
        parts.ds.activation = LastValueActivation(parts.ds.activation)
        first = wcfg.objects[0]
        self._grasp_line = None if first.grasp_yaw is None else \
            (float(first.grasp_yaw), float(first.grasp_period))
        self._line_estimate = (0.0, 0.0)
        if self._unblock is not None:
            self._unblock.reset()
        self._grasp_since = None
        self._target_xy = None
        self._timings = []
        self._n_scene = 0
        self._clouds = []
        return parts

    def build_estimator(self, cfg: DictConfig, plant: Any, rng: np.random.Generator) -> Any:
        if cfg.get("estimator") is None:
            raise ValueError("task search_grasp needs an estimator (estimator=particle_filter)")
        return build_component(cfg, "estimator", plant=plant, rng=rng)

    def close(self, parts: LoopParts) -> None:
        model = getattr(parts.estimator, "model", None)
        if model is not None:
            model.close()
        super().close(parts)

    # --- per step ------------------------------------------------------------------------
    def on_step(self, step: Step, parts: LoopParts) -> None:
        belief, obs, plant = step.belief, step.obs, parts.plant
        if self._target_xy is None or belief.updated:
            self._target_xy = self._target(belief)
            if self._grasp_line is not None:
                self._line_estimate = self._grasp_line_estimate(belief)
        grasp_point = np.array([self._target_xy[0], self._target_xy[1], self._grasp_z])
        h = float(parts.ds.h(step.s))
        links = {c.link for c in obs.contacts}
        fingers = len({f for f in FINGERS for link in links if link.startswith(f)}) if links else 0
        closure = float(obs.extra.get("finger_closure", 0.0))
        lift = 0.0
        if self._unblock is not None:
            # sensed alone (no ground truth): two fingers touching and the hand closed
            holding = fingers >= 2 and closure >= 0.3
            lift = self._unblock.update(obs.t, obs.x, grasp_point, bool(links), holding,
                                        searching=h < 0.5)
        attractor = grasp_point + np.array([0.0, 0.0, lift])
        parts.ds.od.attractor = attractor
        plant.set_attractor(attractor if h >= self.finger_gate else None)
        wrist = self._turn_wrist(plant, obs, h, grasp_point, bool(links)) \
            if self._grasp_line else 0.0
        upd = bool(belief.updated)
        above = [c.position for c in obs.contacts if c.position[2] > self._table + TABLE_MARGIN]
        touch = np.mean(above, axis=0) if above else np.full(3, np.nan)
        step.extra.update({
            "altitude": float(obs.x[2] - self._table),
            "contact_links": float(len(links)),
            "finger_contacts": float(fingers),
            "finger_closure": float(obs.extra.get("finger_closure", 0.0)),
            "filter_updated": float(upd),
            "filter_update_s": float(belief.extra.get("update_s", 0.0)) if upd else 0.0,
            "wrist_yaw": wrist,
            "lifting": float(lift > 0.0),
            "estimate_x": float(belief.mean[0]),
            "estimate_y": float(belief.mean[1]),
            "estimate_yaw": float(belief.mean[2]),
            "contact_x": float(touch[0]),
            "contact_y": float(touch[1]),
        })
        if upd:
            self._timings.append({
                "t": float(obs.t), "n_particles": int(len(belief.particles)),
                "n_evaluated": int(belief.extra.get("n_evaluated", 0)),
                "update_s": float(belief.extra.get("update_s", 0.0)),
                "ess": float(belief.extra.get("ess", 0.0)),
                "resampled": bool(belief.extra.get("resampled", False))})

    def on_truth(self, step: Step, truth: GroundTruth, parts: LoopParts) -> None:
        """The errors against the true object position, and when the grasp first holds."""
        true_xy = np.asarray(truth.object_poses)[0, :2]
        step.extra["object_x"], step.extra["object_y"] = float(true_xy[0]), float(true_xy[1])
        step.extra["object_yaw"] = float(np.asarray(truth.object_poses)[0, 2])
        step.extra["estimate_error"] = norm(step.belief.mean[:2] - true_xy)
        step.extra["reach_distance"] = norm(step.obs.x[:2] - true_xy)
        step.extra["reach_distance_3d"] = norm(
            step.obs.x[:3] - np.array([true_xy[0], true_xy[1], self._grasp_z]))
        if self._grasp_line is not None:
            grasp_yaw, period = self._grasp_line
            line = float(np.asarray(truth.object_poses)[0, 2]) + grasp_yaw
            offset = np.asarray(step.belief.mean[:2], dtype=float) - true_xy
            step.extra["estimate_error_on_line"] = abs(
                float(offset @ np.array([np.cos(line), np.sin(line)])))
            step.extra["grasp_line_error"] = min(
                abs(wrap(self._closing_line - line - shift, period))
                for shift in (0.0, HAND_PERIOD))
        if self._grasped(step.extra) and self._grasp_since is None:
            self._grasp_since = float(step.obs.t)

    def _target(self, belief: Any) -> np.ndarray:
        mean = np.asarray(belief.mean[:2], dtype=float)
        if self.estimate == "mean":
            return mean
        start = mean if self._target_xy is None else self._target_xy
        return seek_mode(np.asarray(belief.particles)[:, :2], np.asarray(belief.weights), start,
                         self.mode_bandwidth)

    def _grasp_line_estimate(self, belief: Any) -> tuple[float, float]:
        """World yaw of the object's grasp line by the particles near the attractor (the
        mean shift's kernel; all of them for ``estimate=mean``), and its concentration."""
        grasp_yaw, period = self._grasp_line
        particles, weights = np.asarray(belief.particles), np.asarray(belief.weights)
        if self.estimate == "mode":
            d2 = np.sum((particles[:, :2] - self._target_xy) ** 2, axis=1)
            weights = weights * np.exp(-0.5 * d2 / self.mode_bandwidth**2)
        return axial_mean(particles[:, 2] + grasp_yaw, weights, period)

    def _turn_wrist(self, plant: Any, obs: Any, h: float, grasp_point: np.ndarray,
                    touching: bool) -> float:
        """Command the wrist's yaw towards the estimated grasp line; returns the command.

        Only in free space: while a tactile link touches, the wrist holds its yaw (turning
        would sweep the fingers over the object, or twist it out of a closing hand)."""
        controller = plant.controller
        current = controller.palm_yaw(tuple(obs.extra["palm_orientation"]))
        self._closing_line = controller.reference_yaw + current
        if touching:
            return controller.wrist_yaw
        line, concentration = self._line_estimate
        wanted = nearest_wrist_yaw(line - controller.reference_yaw, current,
                                   self._grasp_line[1])
        distance = norm(obs.x[:2] - grasp_point[:2])
        yaw = turn_weight(h, distance, concentration, self.wrist_near, self.wrist_far) * wanted
        controller.set_wrist_yaw(yaw)
        return yaw

    def _grasped(self, extra: dict[str, float]) -> bool:
        return bool(grasp_holds(extra, self.tolerance))

    def should_stop(self, step: Step) -> bool:
        return (self.stop_after_grasp is not None and self._grasp_since is not None
                and step.obs.t - self._grasp_since >= float(self.stop_after_grasp))

    # --- logging -------------------------------------------------------------------------
    def log_scene(self, logger: Any, step: Step, parts: LoopParts) -> None:
        super().log_scene(logger, step, parts)
        t, belief = step.obs.t, step.belief
        for msg in self._timings:
            logger.write("/filter/timing", "emds_lab.FilterTiming", msg, msg["t"])
        self._timings = []
        mean = belief.mean
        half = 0.5 * float(mean[2])
        est = fg.frame_transform(t, "world", "object_estimate", (mean[0], mean[1], self._table),
                                 (0.0, 0.0, np.sin(half), np.cos(half)))
        logger.write("/filter/estimate", "foxglove.FrameTransforms", fg.frame_transforms([est]), t)
        if self._n_scene % self.particles_every == 0:
            pts = np.column_stack([belief.particles[:, :2],
                                   np.full(len(belief.particles), self._table + 0.005)])
            logger.write(PARTICLES_TOPIC, "foxglove.PointCloud",
                         fg.point_cloud(t, "world", pts, belief.weights, "weight"), t)
            # as logged (float32), so that a replay draws the same figures
            cloud = np.column_stack([pts, belief.weights]).astype("<f4").astype(float)
            self._clouds.append((float(t), cloud))
        self._n_scene += 1

    # --- results -------------------------------------------------------------------------
    def metrics(self, traj: Trajectory, parts: LoopParts | None = None) -> dict[str, Any]:
        return trial_metrics(traj, self.tolerance) | super().metrics(traj, parts)

    def plots(self, traj: Trajectory, out_dir: Path, cfg: DictConfig | None = None) -> list[Path]:
        if not self.plot:
            return []
        from .plots import object_footprint, plot_fig6, plot_fig7
        out_dir = Path(out_dir)
        return [plot_fig7(traj, out_dir / "fig7_s_h_altitude.png", self.name, self.tolerance),
                plot_fig6(traj, out_dir / "fig6_search.png", object_footprint(cfg), self.name)]

    def animate(self, traj: Trajectory, path: Path, cfg: DictConfig | None = None) -> Path:
        """The top view over time (:func:`~emds_lab.experiments.exp1.animate.animate_search`)."""
        from .animate import animate_search
        from .plots import object_footprint
        return animate_search(traj, path, object_footprint(cfg), self.name)
