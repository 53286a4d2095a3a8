"""Tactile contacts of the hand (or probe) and the wrist force-torque reading.

Sign conventions
----------------
* A :class:`~emds_lab.types.Contact` normal points from the touched object
  towards the sensing link. PyBullet's ``contactNormalOnB`` points from body
  B to body A, so it is used as is when the robot is body A and negated when
  the robot is body B.
* The contact position is the point on the sensing link's surface
  (``positionOnA`` of the robot side), where a tactile skin would measure it.
* The wrist wrench is the force and torque that the environment applies to
  the end effector (everything distal to the sensor), in the world frame,
  the torque taken about the sensor origin (the flange's mounting face).
  The end effector's own weight is removed; inertial forces are not.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import pybullet as p

from emds_lab.sim.robot import RobotHandle
from emds_lab.types import Contact


class TactileSensor:
    """Reads the contact points of every tactile link with anything but the robot.

    Parameters
    ----------
    client_id : int
    robot : RobotHandle
    ignore_bodies : iterable of int
        Bodies whose contacts are not reported (e.g. the table).
    max_distance : float
        Manifold points farther apart than this (m) are not contacts.
    """

    def __init__(
        self,
        client_id: int,
        robot: RobotHandle,
        ignore_bodies: Iterable[int] = (),
        max_distance: float = 1e-3,
    ):
        self.client_id = client_id
        self.robot = robot
        self.ignore_bodies = frozenset(ignore_bodies)
        self.max_distance = max_distance
        self._names = {idx: name for name, idx in robot.tactile_links.items()}

    def read(self) -> list[Contact]:
        """All current contact points of the tactile links.

        Returns
        -------
        list of Contact
            One entry per contact point (a link may have several).
        """
        body = self.robot.body_id
        contacts = []
        for pt in p.getContactPoints(bodyA=body, physicsClientId=self.client_id):
            body_a, body_b = pt[1], pt[2]
            if body_a == body_b or pt[8] > self.max_distance:
                continue
            if body_a == body:
                link, other, position, sign = pt[3], body_b, pt[5], 1.0
            else:
                link, other, position, sign = pt[4], body_a, pt[6], -1.0
            name = self._names.get(link)
            if name is None or other in self.ignore_bodies:
                continue
            normal = np.array(pt[7]) if sign > 0.0 else -np.array(pt[7])  # = * sign
            contacts.append(Contact(name, np.array(position), normal, max(0.0, float(pt[9]))))
        return contacts


class WristForceTorqueSensor:
    """The wrist force-torque sensor (the ``wrist_ft_joint`` reaction), world frame.

    Parameters
    ----------
    client_id : int
    robot : RobotHandle
    gravity : array, shape (3,)
        Gravity vector of the world, to remove the end effector's weight.
    """

    def __init__(self, client_id: int, robot: RobotHandle, gravity=(0.0, 0.0, -9.81)):
        self.client_id = client_id
        self.robot = robot
        self.gravity = np.asarray(gravity, dtype=float)
        body = robot.body_id
        self._masses = [
            p.getDynamicsInfo(body, j, physicsClientId=client_id)[0] for j in robot.ee_links
        ]
        self._total_mass = float(sum(self._masses))
        self._gravity = [float(g) for g in self.gravity]

    def read(self) -> np.ndarray:
        """The external wrench on the end effector (module doc for conventions).

        Returns
        -------
        array, shape (6,)
            ``(fx, fy, fz, tx, ty, tz)`` in N and N m, world frame.
        """
        c, body = self.client_id, self.robot.body_id
        raw = p.getJointState(body, self.robot.ft_joint, physicsClientId=c)[2]
        sensor = p.getLinkState(body, self.robot.palm_link, physicsClientId=c)
        # The reaction is the wrench the arm applies on the sensor's child link,
        # in that link's inertial frame, the moment taken about its centre of
        # mass. Rotate it to the world, move the moment to the sensor origin,
        # negate it and remove the end effector's weight M g (acting at the
        # end effector's centre of mass). Plain floats: numpy is slower on 3-vectors.
        r = p.getMatrixFromQuaternion(sensor[1])
        support = _rotate(r, raw[0], raw[1], raw[2])
        moment = _rotate(r, raw[3], raw[4], raw[5])
        origin, com_link = sensor[4], sensor[0]
        lever = [com_link[i] - origin[i] for i in range(3)]
        moment = [m + t for m, t in zip(moment, _cross(lever, support))]
        com = [0.0, 0.0, 0.0]
        for mass, state in zip(self._masses, p.getLinkStates(
                body, self.robot.ee_links, physicsClientId=c)):
            for i in range(3):
                com[i] += mass * state[0][i]
        total = self._total_mass
        lever = [com[i] / total - origin[i] for i in range(3)]
        weight = [total * g for g in self._gravity]
        gravity_moment = _cross(lever, weight)
        return np.array(
            [-support[i] - weight[i] for i in range(3)]
            + [-moment[i] - gravity_moment[i] for i in range(3)]
        )


def _rotate(r: tuple, x: float, y: float, z: float) -> list[float]:
    """``R @ (x, y, z)`` with R a row-major 9-tuple."""
    return [r[0] * x + r[1] * y + r[2] * z, r[3] * x + r[4] * y + r[5] * z,
            r[6] * x + r[7] * y + r[8] * z]


def _cross(a, b) -> list[float]:
    """Cross product of two 3-sequences (numpy.cross costs ~20 us on small arrays)."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
