"""The PyBullet world of the experiments: plane, table, robot, objects.

World frame: z up, the plane at z = 0, the table top at ``table_height``;
the robot base stands on the table top at ``robot_base`` (x, y); objects
stand on the table top, placed by a planar pose (x, y, yaw) of their object
frame (see :mod:`emds_lab.sim.objects`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pybullet as p
import pybullet_data

from emds_lab.sim._config import dataclass_from_dict
from emds_lab.sim.objects import (
    ObjectSpec,
    create_object_body,
    get_object_spec,
    planar_pose_to_world,
)
from emds_lab.sim.quiet import silenced_fds
from emds_lab.sim.robot import DEFAULT_REST_POSTURE, RobotHandle, load_robot

log = logging.getLogger(__name__)

#: Half-widths of the paper's pose prior: x, y in metres, yaw in radians.
DEFAULT_POSE_BOX = (0.1, 0.1, math.pi / 2)


@dataclass
class ObjectConfig:
    """One object of the world.

    Attributes
    ----------
    name : str
        A built-in object (``cylinder``, ``cross``, ``drill``), or the name of
        ``spec`` when that is given.
    spec : dict or None
        An object definition (see :meth:`ObjectSpec.from_dict`) instead of
        a built-in.
    pose : tuple of float, shape (3,), or None
        Planar pose (x, y, yaw). None: drawn uniformly in ``pose_box``
        around ``nominal_xy`` from the world's generator (or the nominal
        point with yaw 0 when the world has no generator).
    nominal_xy : tuple of float, shape (2,)
    pose_box : tuple of float, shape (3,)
        Half-widths of the uniform draw (x, y in m, yaw in rad).
    fixed : bool
        Fixed to the table (static) or movable.
    grasp_yaw : float or None
        For the grasping task, not the world: the direction (rad, in the object frame,
        about its z) of the line the hand's fingers should close along; None: any (a
        round object).
    grasp_period : float
        The angle (rad, in (0, pi]) after which that line repeats by the object's symmetry
        (pi: a line).
    """

    name: str = "cylinder"
    spec: dict[str, Any] | None = None
    pose: tuple[float, float, float] | None = None
    nominal_xy: tuple[float, float] = (0.6, 0.0)
    pose_box: tuple[float, float, float] = DEFAULT_POSE_BOX
    fixed: bool = True
    grasp_yaw: float | None = None
    grasp_period: float = math.pi

    def __post_init__(self) -> None:
        if self.grasp_yaw is not None and not math.isfinite(float(self.grasp_yaw)):
            raise ValueError(f"object.grasp_yaw must be a finite angle (rad) or null, "
                             f"got {self.grasp_yaw!r}")
        if not 0.0 < float(self.grasp_period) <= math.pi + 1e-9:
            raise ValueError(f"object.grasp_period must be in (0, pi] rad, "
                             f"got {self.grasp_period!r}")

    def object_spec(self) -> ObjectSpec:
        """The :class:`ObjectSpec` this entry describes."""
        if self.spec is not None:
            return ObjectSpec.from_dict({"name": self.name, **dict(self.spec)})
        return get_object_spec(self.name)


@dataclass
class WorldConfig:
    """Configuration of a :class:`World` (the ``world`` config group).

    Attributes
    ----------
    gui : bool
        Open the PyBullet GUI (never needed; DIRECT otherwise).
    dt : float
        Physics time step (s); 0.001 is 1 kHz torque control.
    gravity : tuple of float, shape (3,)
    table_position : tuple of float, shape (2,)
        Centre of the table top (x, y).
    table_size : tuple of float, shape (2,)
        Table top extent along x and y (m).
    table_height : float
        World z of the table top (m).
    end_effector : {"hand", "probe"}
    robot_base : tuple of float, shape (2,)
        Robot base (x, y) on the table top.
    robot_base_yaw : float
    rest_posture : tuple of float, shape (7,)
    objects : list of ObjectConfig
    """

    gui: bool = False
    dt: float = 0.001
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    table_position: tuple[float, float] = (0.45, 0.0)
    table_size: tuple[float, float] = (1.3, 1.0)
    table_height: float = 0.6
    end_effector: str = "hand"
    robot_base: tuple[float, float] = (0.0, 0.0)
    robot_base_yaw: float = 0.0
    rest_posture: tuple[float, ...] = DEFAULT_REST_POSTURE
    objects: list[ObjectConfig] = field(default_factory=lambda: [ObjectConfig()])

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> WorldConfig:
        """Build from a plain mapping (e.g. ``OmegaConf.to_container(cfg.world)``)."""
        data = dict(data)
        nested = {}
        if data.get("objects") is not None:
            nested["objects"] = [
                o if isinstance(o, ObjectConfig)
                else dataclass_from_dict(ObjectConfig, dict(o), f"world.objects[{i}]")
                for i, o in enumerate(data["objects"])
            ]
        else:
            data.pop("objects", None)
        return dataclass_from_dict(cls, data, "world", **nested)


def draw_object_pose(
    rng: np.random.Generator,
    nominal_xy: Sequence[float],
    box: Sequence[float] = DEFAULT_POSE_BOX,
) -> np.ndarray:
    """Draw a planar pose uniformly in a box around a nominal point.

    Parameters
    ----------
    rng : numpy.random.Generator
    nominal_xy : array, shape (2,)
    box : array, shape (3,)
        Half-widths (x_l, y_l, theta_l): the pose is uniform in
        ``[-x_l, x_l] x [-y_l, y_l] x [-theta_l, theta_l]`` around
        ``(nominal_x, nominal_y, 0)``.

    Returns
    -------
    array, shape (3,)
        ``(x, y, yaw)``.
    """
    half = np.asarray(box, dtype=float)
    offset = rng.uniform(-half, half)
    return np.array([nominal_xy[0], nominal_xy[1], 0.0]) + offset


def yaw_from_quaternion(q: Sequence[float]) -> float:
    """Rotation about world z of a quaternion (x, y, z, w)."""
    x, y, z, w = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class World:
    """A physics client holding plane, table, robot and objects.

    Parameters
    ----------
    config : WorldConfig
    rng : numpy.random.Generator, optional
        Draws the poses of objects whose ``pose`` is None.

    Attributes
    ----------
    client_id : int
    robot : RobotHandle
    object_ids : list of int
    object_specs : list of ObjectSpec
    plane_id, table_id : int
    t : float
        Simulated time since creation (s).
    """

    def __init__(self, config: WorldConfig | None = None, rng: np.random.Generator | None = None):
        self.config = config or WorldConfig()
        cfg = self.config
        if cfg.dt <= 0.0 or cfg.dt > 0.01:
            raise ValueError(f"world.dt must be in (0, 0.01] s, got {cfg.dt}")
        with silenced_fds():
            self.client_id = p.connect(p.GUI if cfg.gui else p.DIRECT)
        if self.client_id < 0:
            raise RuntimeError("PyBullet could not connect (world.gui=true needs a display)")
        c = self.client_id
        p.setTimeStep(cfg.dt, physicsClientId=c)
        p.setGravity(*cfg.gravity, physicsClientId=c)
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=c)
        with silenced_fds():
            self.plane_id = p.loadURDF(
                str(pybullet_data.getDataPath()) + "/plane.urdf", physicsClientId=c
            )
        self.table_id = self._create_table()
        base = (cfg.robot_base[0], cfg.robot_base[1], cfg.table_height)
        self.robot: RobotHandle = load_robot(
            c, cfg.end_effector, base, cfg.robot_base_yaw, tuple(cfg.rest_posture)
        )
        self.object_specs: list[ObjectSpec] = []
        self.object_ids: list[int] = []
        for obj in cfg.objects:
            spec = obj.object_spec()
            if obj.pose is not None:
                pose = np.asarray(obj.pose, dtype=float)
            elif rng is not None:
                pose = draw_object_pose(rng, obj.nominal_xy, obj.pose_box)
            else:
                pose = np.array([obj.nominal_xy[0], obj.nominal_xy[1], 0.0])
            self.object_specs.append(spec)
            self.object_ids.append(
                create_object_body(c, spec, pose, cfg.table_height, fixed=obj.fixed)
            )
            log.debug("object %s at %s", spec.name, np.round(pose, 4))
        self.t = 0.0

    def _create_table(self) -> int:
        cfg, c = self.config, self.client_id
        half = [cfg.table_size[0] / 2, cfg.table_size[1] / 2, cfg.table_height / 2]
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
        visual = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half, rgbaColor=[0.6, 0.45, 0.3, 1.0], physicsClientId=c
        )
        position = [cfg.table_position[0], cfg.table_position[1], cfg.table_height / 2]
        return p.createMultiBody(0.0, shape, visual, position, physicsClientId=c)

    def step(self) -> None:
        """Advance the physics by one time step ``config.dt``."""
        p.stepSimulation(physicsClientId=self.client_id)
        self.t += self.config.dt

    def object_poses(self) -> np.ndarray:
        """Planar poses of all objects.

        Returns
        -------
        array, shape (n_objects, 3)
            ``(x, y, yaw)`` of each object frame.
        """
        return self.planar_poses(self.object_world_poses())

    @staticmethod
    def planar_poses(world_poses: Sequence[tuple[Sequence[float], Sequence[float]]]
                     ) -> np.ndarray:
        """``(x, y, yaw)`` rows, shape (n, 3), of 6-D poses ``(position, quaternion xyzw)``."""
        poses = np.empty((len(world_poses), 3))
        for i, (pos, quat) in enumerate(world_poses):
            poses[i] = (pos[0], pos[1], yaw_from_quaternion(quat))
        return poses

    def object_world_poses(self) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
        """Full 6-D poses ``(position (3,), quaternion xyzw (4,))`` of all objects."""
        return [
            p.getBasePositionAndOrientation(body, physicsClientId=self.client_id)
            for body in self.object_ids
        ]

    def set_object_pose(self, index: int, pose_xy_yaw: Sequence[float]) -> None:
        """Teleport object ``index`` to a planar pose on the table (velocity zero)."""
        position, orientation = planar_pose_to_world(pose_xy_yaw, self.config.table_height)
        body = self.object_ids[index]
        c = self.client_id
        p.resetBasePositionAndOrientation(body, position, orientation, physicsClientId=c)
        p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=c)

    def link_world_poses(self) -> dict[str, tuple[tuple[float, ...], tuple[float, ...]]]:
        """World poses of every robot link frame (URDF link frames), by link name.

        Returns
        -------
        dict of str to (position (3,), quaternion xyzw (4,))
        """
        c, body = self.client_id, self.robot.body_id
        base = p.getBasePositionAndOrientation(body, physicsClientId=c)
        poses = {self.robot.link_names[-1]: base}
        links = [j for j in self.robot.link_names if j >= 0]
        states = p.getLinkStates(body, links, computeForwardKinematics=1, physicsClientId=c)
        for j, state in zip(links, states):
            poses[self.robot.link_names[j]] = (state[4], state[5])
        return poses

    def close(self) -> None:
        """Disconnect the physics client (safe to call twice)."""
        if self.client_id >= 0:
            client, self.client_id = self.client_id, -1
            if p.isConnected(client):
                p.disconnect(client)

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
