"""Passive DS controller for the arm (Kronander & Billard 2016), plain form.

The damping matrix has its first eigenvector along the desired velocity
``f``::

    D = Q diag(l1, l2, l2) Q^T = l2 I + (l1 - l2) e e^T,   e = f / |f|

(the second form is the same matrix for any orthonormal completion of Q,
so Q is never built). When ``|f|`` is tiny the previous ``e`` is kept. The
task-space force and the joint torques are::

    F   = -D xdot + l1 f
    M   = K_r e_R - D_r w                        (palm orientation held)
    tau = Jv^T F + Jw^T M + g(q) + N^T (K_n (q_rest - q) - D_n qdot)

with ``g`` the gravity torques (``calculateInverseDynamics`` at zero
velocity and acceleration) and ``N = I - J^+ J`` the null-space projector
of the 6 x 7 Jacobian ``J = [Jv; Jw]``. Along ``f`` the controller is a
damper towards the desired speed; across it, a pure damper with gain l2.

Damping torques are explicit, so the gains must respect the stability limit
``dt * gain / inertia < 2`` of the lightest joint at the physics step. At
dt = 1 ms with the hand (and the URDF inertias), rotational damping
2 N m s/rad is stable and 5 is not; null-space damping 10 is still stable.
The defaults (0.5 and 1) leave a wide margin.
The stiffness terms (palm orientation, rest posture) are springs, so the
controller stays passive with them. The held palm orientation is the
configured one turned about the world vertical by a wrist yaw the task may
set (:meth:`PassiveDSController.set_wrist_yaw`; 0 after a reset).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from emds_lab.sim.robot import RobotHandle
from emds_lab.vec import all_finite, norm

#: Palm pointing down, thumb away from the robot (rotation of pi about world y):
#: the orientation of the rest posture.
PALM_DOWN = (0.0, 1.0, 0.0, 0.0)


@dataclass
class ControllerConfig:
    """Gains of :class:`PassiveDSController` (the ``controller`` config group).

    Attributes
    ----------
    damping_along : float
        l1, damping along the desired velocity (N s/m); the paper: 130.
    damping_across : float
        l2, damping across it (N s/m).
    max_speed : float or None
        Desired velocities are scaled down to this norm (m/s); the paper's
        DS speed is at most 0.07 m/s, bounding the force at l1 * 0.07 = 9.1 N.
    orientation : tuple of float, shape (4,)
        Target palm orientation, quaternion (x, y, z, w) in the world.
    rot_stiffness : float
        K_r (N m/rad).
    rot_damping : float
        D_r (N m s/rad).
    null_stiffness : float
        K_n towards the rest posture (N m/rad).
    null_damping : float
        D_n (N m s/rad).
    min_direction_speed : float
        Below this ``|f|`` (m/s) the damping basis is kept.
    compensate_joint_damping : bool
        Add the URDF's joint damping back (``+ d qdot``), as friction
        compensation on a real arm; without it the URDF damping (0.5 N m s/rad
        on the iiwa) slows the tracking.
    """

    damping_along: float = 130.0
    damping_across: float = 100.0
    max_speed: float | None = 0.07
    orientation: tuple[float, float, float, float] = PALM_DOWN
    rot_stiffness: float = 5.0
    rot_damping: float = 0.5
    null_stiffness: float = 2.0
    null_damping: float = 1.0
    min_direction_speed: float = 1e-4
    compensate_joint_damping: bool = False

    def __post_init__(self) -> None:
        for key in ("damping_along", "damping_across"):
            if getattr(self, key) <= 0.0:
                raise ValueError(f"controller.{key} must be > 0 N s/m, got {getattr(self, key)}")
        for key in ("rot_stiffness", "rot_damping", "null_stiffness", "null_damping"):
            if getattr(self, key) < 0.0:
                raise ValueError(f"controller.{key} must be >= 0, got {getattr(self, key)}")
        if self.max_speed is not None and not self.max_speed > 0.0:
            raise ValueError(f"controller.max_speed must be > 0 m/s or null, got {self.max_speed}")
        if len(self.orientation) != 4:
            raise ValueError(
                f"controller.orientation must be a quaternion (x, y, z, w), got {self.orientation}"
            )


def damping_matrix(direction: np.ndarray, along: float, across: float) -> np.ndarray:
    """``Q diag(along, across, across) Q^T`` with Q's first column ``direction``.

    Parameters
    ----------
    direction : array, shape (3,)
        Unit vector.
    along, across : float

    Returns
    -------
    array, shape (3, 3)
    """
    return across * np.eye(3) + (along - across) * np.outer(direction, direction)


def passive_ds_force(
    xdot: np.ndarray,
    f: np.ndarray,
    direction: np.ndarray,
    along: float,
    across: float,
    min_speed: float = 1e-4,
) -> tuple[np.ndarray, np.ndarray]:
    """Task-space force of the plain passive DS controller.

    Parameters
    ----------
    xdot : array, shape (3,)
        Measured velocity.
    f : array, shape (3,)
        Desired velocity.
    direction : array, shape (3,)
        Previous first damping axis (kept when ``|f| < min_speed``).
    along, across : float
        Damping eigenvalues l1 and l2.

    Returns
    -------
    force : array, shape (3,)
        ``-D xdot + along * f``.
    direction : array, shape (3,)
        The first damping axis used.
    """
    speed = math.sqrt(float(f @ f))
    if speed > min_speed:
        direction = f / speed
    along_x = float(direction @ xdot)
    force = -across * xdot - (along - across) * along_x * direction + along * f
    return force, direction


def orientation_error(current: tuple, target: tuple) -> np.ndarray:
    """Rotation vector (world frame) taking ``current`` to ``target``.

    Both are quaternions (x, y, z, w); the error is ``2 * vec(q_t q_c^-1)``
    with the sign giving the short way (exact axis, angle error below 1 %
    up to about 0.5 rad).

    Returns
    -------
    array, shape (3,)
    """
    cx, cy, cz, cw = current
    tx, ty, tz, tw = target
    # q_t * conj(q_c)
    w = tw * cw + tx * cx + ty * cy + tz * cz
    x = -tw * cx + tx * cw - ty * cz + tz * cy
    y = -tw * cy + ty * cw - tz * cx + tx * cz
    z = -tw * cz + tz * cw - tx * cy + ty * cx
    s = 2.0 if w >= 0.0 else -2.0
    return np.array([s * x, s * y, s * z])


def yaw_turned(orientation: tuple, yaw: float) -> tuple[float, float, float, float]:
    """``orientation`` (quaternion x, y, z, w) turned by ``yaw`` about the world z axis."""
    x, y, z, w = orientation
    hz, hw = math.sin(0.5 * yaw), math.cos(0.5 * yaw)
    # (0, 0, hz, hw) * (x, y, z, w)
    return (hw * x - hz * y, hw * y + hz * x, hw * z + hz * w, hw * w - hz * z)


def horizontal_angle(reference: tuple, orientation: tuple) -> float:
    """Angle about world z from ``reference``'s x axis to ``orientation``'s (quaternions
    x, y, z, w), both projected on the horizontal plane (rad, in [-pi, pi])."""
    ax = np.array(p.getMatrixFromQuaternion(reference)).reshape(3, 3)[:, 0]
    bx = np.array(p.getMatrixFromQuaternion(orientation)).reshape(3, 3)[:, 0]
    return math.atan2(ax[0] * bx[1] - ax[1] * bx[0], ax[0] * bx[0] + ax[1] * bx[1])


class PassiveDSController:
    """Torque controller of the iiwa tracking a desired grasp-point velocity.

    Every term of the torque law (module doc) is linear in the arm's joint
    velocities once the configuration-dependent matrices are known::

        tau = A qdot + b,
        A = -(Jv^T D Jv + D_r Jw^T Jw + D_n N) + D_c,
        b = l1 Jv^T f + K_r Jw^T e_R + K_n N (q_rest - q) + g(q),

    with ``D_c`` the optional compensation of the URDF's own joint damping.
    :meth:`update_model` computes ``A`` and ``b`` (Jacobian, gravity,
    orientation error, projector: the costly part); :meth:`torque` applies
    them to fresh joint velocities every physics step. ``A``'s damping part
    is symmetric negative semi-definite for any Jacobian, so updating the
    model less often than every step never makes the damping inject energy.

    Parameters
    ----------
    client_id : int
    robot : RobotHandle
    config : ControllerConfig

    Attributes
    ----------
    desired_velocity : array, shape (3,)
        The last commanded velocity, after the speed cap.
    gravity : array, shape (n_dof,)
        Gravity torques of every movable joint at the last model update.
    torques : array, shape (7,)
        The last arm torques computed.
    """

    def __init__(self, client_id: int, robot: RobotHandle, config: ControllerConfig | None = None):
        self.client_id = client_id
        self.robot = robot
        self.config = config or ControllerConfig()
        norm = math.sqrt(sum(v * v for v in self.config.orientation))
        self._orientation = tuple(v / norm for v in self.config.orientation)
        self._target = self._orientation
        self._zeros = [0.0] * robot.n_dof
        self._arm = list(robot.arm_joints)
        self._offset = list(robot.grasp_offset)
        self._rest = np.asarray(robot.rest_posture, dtype=float)
        urdf_damping = [p.getJointInfo(robot.body_id, j, physicsClientId=client_id)[6]
                        for j in self._arm]
        self._compensation = np.diag(urdf_damping if self.config.compensate_joint_damping
                                     else [0.0] * 7)
        self._eye7 = np.eye(7)
        self._regulariser = 1e-6 * np.eye(6)
        self._across = self.config.damping_across * np.eye(3)
        self._block = self.config.rot_damping * np.eye(6)  # upper-left 3 x 3 set per update
        self._wrench = np.zeros(6)
        self.reset()

    def reset(self) -> None:
        """Zero the command, forget the damping basis and the model, and hold the palm at
        the configured orientation again (wrist yaw 0)."""
        self.desired_velocity = np.zeros(3)
        self.wrist_yaw = 0.0
        self._target = self._orientation
        self.torques = np.zeros(7)
        self.gravity = np.zeros(self.robot.n_dof)
        self._direction = np.array([1.0, 0.0, 0.0])
        self._a = np.zeros((7, 7))
        self._b = np.zeros(7)

    def set_desired_velocity(self, xdot_des: np.ndarray) -> None:
        """Store the desired grasp-point velocity (shape (3,)), capped at ``max_speed``.

        Takes effect at the next :meth:`update_model`.
        """
        f = np.array(xdot_des, dtype=float).reshape(3)
        if not all_finite(f):
            raise ValueError(f"desired velocity must be finite, got {f}")
        cap = self.config.max_speed
        speed = norm(f)
        if cap is not None and speed > cap:
            f *= cap / speed
        self.desired_velocity = f

    def update_model(self, q: list[float], jacobian: tuple | None = None) -> None:
        """Recompute ``A`` and ``b`` at configuration ``q``.

        Parameters
        ----------
        q : list of float, length n_dof
            Positions of all movable joints (a list: PyBullet's dynamics
            calls crash on numpy arrays). They must be the client's current
            joint state: the palm orientation is read from the client.
        jacobian : (linear, angular), optional
            ``p.calculateJacobian`` of the grasp point at exactly this ``q``
            (zero velocities), when the caller already has it; else computed.
        """
        cfg, c, body = self.config, self.client_id, self.robot.body_id
        lin, ang = jacobian or p.calculateJacobian(
            body, self.robot.grasp_link, self._offset, q, self._zeros, self._zeros,
            physicsClientId=c,
        )
        jac = np.array(lin + ang)[:, :7]  # [Jv; Jw], shape (6, 7)
        self.gravity = np.array(
            p.calculateInverseDynamics(body, q, self._zeros, self._zeros, physicsClientId=c)
        )
        f = self.desired_velocity
        speed = math.sqrt(float(f @ f))
        if speed > cfg.min_direction_speed:
            self._direction = f / speed
        # Jv^T D Jv + D_r Jw^T Jw = J^T blockdiag(D, D_r I) J  (D as in damping_matrix)
        e = self._direction
        block = self._block
        np.multiply(e[:, None], (cfg.damping_along - cfg.damping_across) * e, out=block[:3, :3])
        block[:3, :3] += self._across
        jac_t = jac.T
        jjt = jac @ jac_t
        jjt += self._regulariser  # + 1e-6 I: J J^T stays invertible at singularities
        null = self._eye7 - jac_t @ np.linalg.solve(jjt, jac)  # I - J^+ J, symmetric
        a = jac_t @ block @ jac
        a += cfg.null_damping * null
        self._a = self._compensation - a
        palm = p.getLinkState(body, self.robot.palm_link, physicsClientId=c)[5]
        wrench = self._wrench
        wrench[:3] = cfg.damping_along * f
        wrench[3:] = cfg.rot_stiffness * orientation_error(palm, self._target)
        self._b = jac_t @ wrench + null @ (cfg.null_stiffness * (self._rest - q[:7]))
        self._b += self.gravity[:7]

    def set_wrist_yaw(self, yaw: float) -> None:
        """Hold the palm at the configured orientation turned by ``yaw`` (rad) about the
        world's vertical (the approach axis of a palm pointing down).

        Takes effect at the next :meth:`update_model`.
        """
        yaw = float(yaw)
        if not math.isfinite(yaw):
            raise ValueError(f"wrist yaw must be finite, got {yaw}")
        self.wrist_yaw = yaw
        self._target = yaw_turned(self._orientation, yaw)

    def palm_yaw(self, palm: tuple) -> float:
        """The wrist yaw (rad, as :meth:`set_wrist_yaw` takes it) of a measured palm
        orientation (quaternion x, y, z, w): the angle about the world's vertical from the
        configured palm's x axis to this palm's, both projected on the horizontal plane."""
        return horizontal_angle(self._orientation, palm)

    @property
    def reference_yaw(self) -> float:
        """World yaw (rad) of the configured palm's x axis (thumb towards the fingers)
        projected on the horizontal plane: the hand's closing line at wrist yaw 0."""
        return horizontal_angle((0.0, 0.0, 0.0, 1.0), self._orientation)

    @property
    def velocity_gain(self) -> np.ndarray:
        """``A`` of ``tau = A qdot + b`` at the last model update, shape (7, 7)."""
        return self._a

    @property
    def bias(self) -> np.ndarray:
        """``b`` of ``tau = A qdot + b`` at the last model update, shape (7,)."""
        return self._b

    def torque(self, qd_arm: np.ndarray) -> np.ndarray:
        """Arm torques ``A qdot + b`` for fresh arm joint velocities (shape (7,))."""
        self.torques = self._a @ qd_arm + self._b
        return self.torques
