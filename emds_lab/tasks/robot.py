"""Base of the tasks that run on the PyBullet robot (Experiments 1 and 2).

It builds the plant with the run's generator (object poses are drawn from the seed),
logs the robot, the objects, the contacts and the hand's path to the MCAP log in
Foxglove's types, and provides the metrics every robot task shares.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from omegaconf import DictConfig

from emds_lab.log import foxglove as fg

from .base import Task, build_component, build_ds
from .loop import LoopParts, Step, Trajectory

_PRIMITIVE_COLOR = (0.85, 0.55, 0.2, 0.9)


def primitive_shapes(spec: Any) -> dict[str, list]:
    """Foxglove primitives (object frame) of an :class:`~emds_lab.sim.objects.ObjectSpec`."""
    shapes: dict[str, list] = {"cylinders": [], "spheres": [], "cubes": []}
    for prim in spec.primitives:
        if prim.kind == "cylinder":
            r, h = prim.dimensions
            shapes["cylinders"].append(
                fg.cylinder(prim.position, 2 * r, h, _PRIMITIVE_COLOR, prim.orientation)
            )
        elif prim.kind == "sphere":
            (r,) = prim.dimensions
            shapes["spheres"].extend(fg.spheres([prim.position], 2 * r, _PRIMITIVE_COLOR))
        else:
            shapes["cubes"].append(
                fg.cube(prim.position, prim.dimensions, _PRIMITIVE_COLOR, prim.orientation)
            )
    return shapes


class RobotTask(Task):
    """A task on :class:`~emds_lab.sim.plant.PyBulletPlant`.

    Parameters
    ----------
    name, duration : see :class:`~emds_lab.tasks.base.Task`
    x0 : list of float, shape (3,), optional
        Initial grasp-point position (world frame); None keeps the rest posture.
    path_every : int
        Log a segment of the hand's path every this many logged scenes.
    """

    def __init__(
        self,
        name: str,
        duration: float,
        x0: list[float] | None = None,
        path_every: int = 1,
        **options: Any,
    ) -> None:
        super().__init__(name, duration, **options)
        self.x0 = None if x0 is None else np.asarray(x0, dtype=float)
        self.path_every = max(1, int(path_every))
        self._path: list[np.ndarray] = []
        self._object_specs: list[Any] = []

    def initial_state(self) -> np.ndarray | None:
        return self.x0

    def build(self, cfg: DictConfig, rng: np.random.Generator) -> LoopParts:
        plant = build_component(cfg, "plant", rng=rng)
        try:
            self._object_specs = [o.object_spec() for o in plant.world.config.objects]
            return LoopParts(
                plant=plant,
                ds=build_ds(cfg),
                signal=build_component(cfg, "signal"),
                estimator=self.build_estimator(cfg, plant, rng),
            )
        except Exception:
            plant.close()
            raise

    def build_estimator(self, cfg: DictConfig, plant: Any, rng: np.random.Generator) -> Any:
        """No estimator by default; Experiment 1 builds the particle filter here."""
        return None

    # --- logging -------------------------------------------------------------------------
    def log_scene(self, logger: Any, step: Step, parts: LoopParts) -> None:
        t, plant = step.obs.t, parts.plant
        transforms = [
            fg.frame_transform(t, "world", name, pos, quat)
            for name, (pos, quat) in plant.link_poses().items()
        ]
        # the log shows the true scene (the simulator's objects), read explicitly
        for i, (pos, quat) in enumerate(plant.ground_truth().object_world_poses):
            transforms.append(fg.frame_transform(t, "world", f"object_{i}", pos, quat))
        transforms.append(fg.frame_transform(t, "world", "attractor", step.attractor, (0, 0, 0, 1)))
        logger.write("/tf", "foxglove.FrameTransforms", fg.frame_transforms(transforms), t)

        entities = []
        if step.k == 0:  # object shapes once, attached to their frames (they persist)
            for i, spec in enumerate(self._object_specs):
                entities.append(
                    fg.scene_entity(
                        t, f"object_{i}", f"object_{i}", frame_locked=True, **primitive_shapes(spec)
                    )
                )
        self._path.append(step.obs.x.copy())
        if len(self._path) > self.path_every:
            pts = np.array(self._path)
            entities.append(
                fg.scene_entity(
                    t,
                    "world",
                    f"path_{step.k}",
                    lines=[fg.line_strip(pts, (0.1, 0.8, 0.2, 1.0), 0.004)],
                )
            )
            self._path = [self._path[-1]]
        arrows = [
            fg.arrow(c.position, [0.03 * v * (1 + min(c.force, 10.0)) for v in c.normal],
                     (1.0, 0.1, 0.1, 1.0))
            for c in step.obs.contacts
        ]
        entities.append(fg.scene_entity(t, "world", "contacts", arrows=arrows, lifetime=0.2))
        logger.write("/scene", "foxglove.SceneUpdate", fg.scene_update(entities), t)

    # --- metrics -------------------------------------------------------------------------
    def metrics(self, traj: Trajectory, parts: LoopParts | None = None) -> dict[str, Any]:
        steps = np.linalg.norm(np.diff(traj.x, axis=0), axis=1)
        return {"duration": float(traj.t[-1]), "path_length": float(steps.sum())}
