"""A real main world for the estimation tests: scripted touches of a placed object.

The hand is moved through a sequence of palm poses computed by inverse
kinematics, in small increments (as a continuous motion would, so contact
manifolds stay fresh), and the real tactile contacts of the main world
(``TactileSensor`` after ``performCollisionDetection``) are read at each pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p
from scipy.spatial.transform import Rotation

from emds_lab.sim.objects import ObjectSpec
from emds_lab.sim.robot import joint_positions
from emds_lab.sim.tactile import TactileSensor
from emds_lab.sim.world import ObjectConfig, World, WorldConfig
from emds_lab.types import Contact, Observation

TABLE_HEIGHT = 0.6
NOMINAL_XY = (0.6, 0.0)


@dataclass
class Touch:
    """A horizontal approach of the palm towards a point."""

    target_xy: tuple[float, float]
    direction_deg: float  # approach direction in the world xy plane
    height: float  # palm height above the table top (m)
    start_distance: float = 0.22  # palm start, metres before the target


class TouchWorld:
    """Main world with one fixed object at a true pose, driven by teleports."""

    def __init__(self, object_name: str, true_pose: tuple[float, float, float]):
        cfg = WorldConfig(
            table_height=TABLE_HEIGHT,
            objects=[ObjectConfig(name=object_name, pose=tuple(true_pose), fixed=True)],
        )
        self.world = World(cfg)
        self.client_id = self.world.client_id
        self.robot = self.world.robot
        self.object_spec: ObjectSpec = self.world.object_specs[0]
        self.object_id = self.world.object_ids[0]
        self.sensor = TactileSensor(
            self.client_id, self.robot, ignore_bodies=(self.world.table_id, self.world.plane_id)
        )
        self.t = 0.0

    def close(self) -> None:
        self.world.close()

    def set_palm_pose(self, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """Teleport the arm (IK) so the palm frame is at a pose; fingers stay as they are."""
        c, r = self.client_id, self.robot
        quat = Rotation.from_matrix(rotation).as_quat()
        q = joint_positions(c, r)
        for _ in range(3):  # IK seeded from the current state; refine a few times
            sol = p.calculateInverseKinematics(
                r.body_id, r.palm_link, list(map(float, position)), list(map(float, quat)),
                maxNumIterations=200, residualThreshold=1e-6, physicsClientId=c,
            )
            for k, j in enumerate(r.arm_joints):
                p.resetJointState(r.body_id, j, sol[k], physicsClientId=c)
        q = joint_positions(c, r)
        return q

    def observe(self) -> Observation:
        """Real contacts of the main world at the current configuration."""
        c = self.client_id
        p.performCollisionDetection(physicsClientId=c)
        contacts: list[Contact] = self.sensor.read()
        self.t += 0.25  # longer than the default update period: every observation is fused
        q = joint_positions(c, self.robot)
        return Observation(
            t=self.t, x=np.zeros(3), xdot=np.zeros(3), contacts=contacts, extra={"q": q}
        )

    def approach(self, touch: Touch, step: float = 0.002, observe_every: int = 5,
                 push: int = 0):
        """Move the palm along the approach until contact; yield observations.

        Yields an observation every ``observe_every`` increments while free, then
        one per increment from the first contact until ``push`` increments later.
        """
        ang = np.deg2rad(touch.direction_deg)
        u = np.array([np.cos(ang), np.sin(ang), 0.0])
        up = np.array([0.0, 0.0, 1.0])
        rotation = np.column_stack([up, np.cross(u, up), u])  # x up, z along the approach
        target = np.array([touch.target_xy[0], touch.target_xy[1], TABLE_HEIGHT + touch.height])
        start = touch.start_distance
        while self._touches(target - u * start, rotation):  # start in free space
            start += 0.05
        n_steps = int(round((start + 0.08) / step))
        touching = None
        for k in range(n_steps):
            self.set_palm_pose(target - u * (start - k * step), rotation)
            p.performCollisionDetection(physicsClientId=self.client_id)
            if touching is None and self.sensor.read():
                touching = k
            if touching is not None:  # in contact: report every increment, stop after `push`
                yield self.observe()
                if k >= touching + push:
                    return
                continue
            if k % observe_every == 0:
                yield self.observe()

    def _touches(self, palm_position: np.ndarray, rotation: np.ndarray) -> bool:
        self.set_palm_pose(palm_position, rotation)
        robot, c = self.robot.body_id, self.client_id
        return bool(p.getClosestPoints(robot, self.object_id, 0.005, physicsClientId=c))

    def retreat(self):
        """Move the hand far from the object (no contact) and return one observation."""
        self.set_palm_pose(
            np.array([0.35, 0.0, TABLE_HEIGHT + 0.45]),
            Rotation.from_euler("y", np.pi).as_matrix(),
        )
        return self.observe()
