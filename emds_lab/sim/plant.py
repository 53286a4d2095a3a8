"""The PyBullet plant: the world, the passive DS controller and the fingers as one
:class:`emds_lab.types.Plant`.

One control period (``dt``, e.g. 10 ms) is ``substeps`` physics steps (e.g.
1 ms each). At the start of a period the fingers' closure DS is advanced
(contacts are read once per period); every physics step the arm torques
``A qdot + b`` and the finger PD torques are sent in a single call; the
controller's model (Jacobian, gravity, projector) is refreshed every
``model_update_every`` physics steps. Keeping the per-step Python work to
one state read, a small matrix-vector product and one torque call is what
makes a 30-s trial take a few seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pybullet as p

from emds_lab.sim._config import dataclass_from_dict
from emds_lab.sim.controller import ControllerConfig, PassiveDSController
from emds_lab.sim.fingers import FingerConfig, FingerController
from emds_lab.sim.tactile import TactileSensor, WristForceTorqueSensor
from emds_lab.sim.world import World, WorldConfig
from emds_lab.types import Contact, GroundTruth, Observation, VelocityField
from emds_lab.vec import norm


@dataclass
class PlantConfig:
    """Configuration of :class:`PyBulletPlant` (the ``plant`` config keys).

    Attributes
    ----------
    control_period : float
        Outer-loop period ``dt`` (s); a multiple of the world's physics step.
    model_update_every : int
        Physics steps between controller model updates (1 = every step); the
        model is always updated at the first step of a control period, so a
        new command takes effect at once.
    settle_time : float
        Simulated time (s) run with zero command after :meth:`PyBulletPlant.reset`.
    ik_iterations : int
        Rounds of ``calculateInverseKinematics`` in reset.
    tactile_ignore : tuple of str
        Scene bodies whose contacts the tactile links do not report
        (``"plane"``, ``"table"``).
    read_wrench : bool
        Read the wrist force-torque sensor in :meth:`PyBulletPlant.observe`
        (about 30 us per call); False gives ``wrench=None``.
    controller : ControllerConfig
    fingers : FingerConfig
    """

    control_period: float = 0.01
    model_update_every: int = 10
    settle_time: float = 0.3
    ik_iterations: int = 8
    tactile_ignore: tuple[str, ...] = ()
    read_wrench: bool = True
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    fingers: FingerConfig = field(default_factory=FingerConfig)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PlantConfig:
        """Build from a plain mapping with nested ``controller`` and ``fingers`` mappings."""
        data = dict(data)
        nested = {}
        for key, kind in (("controller", ControllerConfig), ("fingers", FingerConfig)):
            value = data.get(key) or {}
            nested[key] = value if isinstance(value, kind) else \
                dataclass_from_dict(kind, dict(value), f"plant.{key}")
        return dataclass_from_dict(cls, data, "plant", **nested)


class PyBulletPlant:
    """Torque-controlled iiwa with hand or probe in a :class:`World`.

    Parameters
    ----------
    world : World
        The world to drive; the plant owns it from now on (``close`` closes it).
    config : PlantConfig

    Attributes
    ----------
    dt : float
        Control period (s).
    substeps : int
        Physics steps per control period.
    t : float
        Time since the last reset (s).
    attractor : array, shape (3,) or None
        What the finger coupling measures the distance to.
    """

    def __init__(self, world: World, config: PlantConfig | None = None):
        self.world = world
        self.config = config or PlantConfig()
        cfg, physics_dt = self.config, world.config.dt
        ratio = cfg.control_period / physics_dt
        self.substeps = int(round(ratio))
        if self.substeps < 1 or abs(ratio - self.substeps) > 1e-6:
            raise ValueError(
                f"plant.control_period={cfg.control_period} s must be a positive multiple of "
                f"world.dt={physics_dt} s"
            )
        if cfg.model_update_every < 1:
            raise ValueError(
                f"plant.model_update_every must be >= 1, got {cfg.model_update_every}"
            )
        self.dt = self.substeps * physics_dt
        c, robot = world.client_id, world.robot
        self.robot = robot
        self.controller = PassiveDSController(c, robot, cfg.controller)
        self.fingers = FingerController(robot, cfg.fingers)
        scene = {"plane": world.plane_id, "table": world.table_id}
        bad = set(cfg.tactile_ignore) - set(scene)
        if bad:
            raise ValueError(f"plant.tactile_ignore: {sorted(bad)} not in {sorted(scene)}")
        self.tactile = TactileSensor(c, robot, [scene[name] for name in cfg.tactile_ignore])
        self.wrist = WristForceTorqueSensor(c, robot, world.config.gravity)
        self._movable = list(robot.movable_joints)
        self._finger_joints = list(robot.finger_joints)
        self._offset = np.asarray(robot.grasp_offset, dtype=float)
        self._zeros = [0.0] * robot.n_dof
        # Per-step torque law of all joints: tau = W [q0, qd0, q1, qd1, ...] + b.
        # Arm rows: the controller's A on the velocities; finger rows: -k q - d qd.
        n_dof, n_arm = robot.n_dof, 7
        self._qv = np.zeros(2 * n_dof)  # the torque law's state vector, reused
        self._w = np.zeros((n_dof, 2 * n_dof))
        for j in range(n_arm, n_dof):
            self._w[j, 2 * j] = -cfg.fingers.stiffness
            self._w[j, 2 * j + 1] = -cfg.fingers.damping
        self._bias = np.zeros(n_dof)
        self.attractor: np.ndarray | None = None
        self.t = 0.0
        self._contacts: list[Contact] | None = None
        self._observed: tuple[np.ndarray, np.ndarray] | None = None
        self._jacobian: tuple[list[float], tuple] | None = None
        self._states: tuple | None = None  # observe()'s joint states, until a physics step

    @classmethod
    def from_config(
        cls,
        world: dict[str, Any] | None = None,
        plant: dict[str, Any] | None = None,
        rng: np.random.Generator | None = None,
    ) -> PyBulletPlant:
        """Build world and plant from plain mappings (the YAML ``world`` and ``plant`` nodes).

        Parameters
        ----------
        world : dict, optional
            Keys of :class:`~emds_lab.sim.world.WorldConfig` (``objects`` as a
            list of :class:`~emds_lab.sim.world.ObjectConfig` mappings).
        plant : dict, optional
            Keys of :class:`PlantConfig` (``controller`` and ``fingers`` nested).
        rng : numpy.random.Generator, optional
            Draws the object poses left as None.
        """
        world_obj = World(WorldConfig.from_dict(dict(world or {})), rng=rng)
        try:
            return cls(world_obj, PlantConfig.from_dict(dict(plant or {})))
        except Exception:
            world_obj.close()
            raise

    # -- Plant protocol -------------------------------------------------------------
    def reset(self, x0: np.ndarray | None = None) -> Observation:
        """Put the grasp point at ``x0`` (IK, palm at the controller's orientation),
        open the fingers, forget the attractor, settle with zero command, and
        restart the clock.

        Parameters
        ----------
        x0 : array, shape (3,), optional
            World position of the grasp point; None keeps the rest posture.
        """
        robot = self.robot
        q = np.concatenate([robot.rest_posture, robot.finger_open])
        self._reset_joints(q)
        if x0 is not None:
            q[:7] = self._inverse_kinematics(np.asarray(x0, dtype=float).reshape(3))
            self._reset_joints(q)
        self.controller.reset()
        self.fingers.reset()
        self.attractor = None
        self._contacts = None
        self._observed = None
        self._jacobian = None
        self._states = None
        for _ in range(int(round(self.config.settle_time / self.dt))):
            self.step()
        self.t = 0.0
        return self.observe()

    def observe(self) -> Observation:
        """The grasp point's state, tactile contacts, wrist wrench and extras.

        ``extra`` holds ``q`` (n_dof,), ``finger_closure`` (float),
        ``finger_targets`` (n_finger_joints,) and ``palm_orientation`` (quaternion
        xyzw); the true object poses are in :meth:`ground_truth`, not here.
        """
        c, body = self.world.client_id, self.robot.body_id
        states = p.getJointStates(body, self._movable, physicsClientId=c)
        self._states = states  # step() reuses it: the state until the next physics step
        q = [s[0] for s in states]
        qd = np.array([s[1] for s in states[:7]])
        jacobian = p.calculateJacobian(
            body, self.robot.grasp_link, self._offset.tolist(), q, self._zeros, self._zeros,
            physicsClientId=c,
        )
        self._jacobian = (q, jacobian)  # the controller's model at this state (step's k = 0)
        xdot = np.array(jacobian[0])[:, :7] @ qd
        x, palm = self._grasp_pose()
        q = np.array(q)
        self._observed = (x, q[7:])
        return Observation(
            t=self.t,
            x=x,
            xdot=xdot,
            contacts=self.contacts(),
            wrench=self.wrist.read() if self.config.read_wrench else None,
            extra={
                "q": q,
                "finger_closure": self.fingers.closure,
                "finger_targets": self.fingers.targets.copy(),
                "palm_orientation": np.array(palm),
            },
        )

    def ground_truth(self) -> GroundTruth:
        """The objects' true poses now (for metrics and scripted teachers only)."""
        world_poses = self.world.object_world_poses()  # one query per object for both forms
        return GroundTruth(t=self.t, object_poses=self.world.planar_poses(world_poses),
                           object_world_poses=world_poses)

    def command(self, xdot_des: np.ndarray, field: VelocityField | None = None) -> None:
        """Set the desired grasp-point velocity (shape (3,)) for the next step; the
        controller tracks it (``field``, the DS itself, is not needed)."""
        self.controller.set_desired_velocity(xdot_des)

    def set_attractor(self, x: np.ndarray | None) -> None:
        """Set the point (shape (3,)) the finger coupling closes towards; None opens."""
        self.attractor = None if x is None else np.array(x, dtype=float).reshape(3)

    def step(self) -> None:
        """Run one control period: finger DS update, then ``substeps`` physics steps.

        Per physics step all joint torques are ``W (q, qdot) + b`` (arm: the
        controller's ``A`` and ``b``; fingers: PD plus gravity, their torque
        limit applied to the targets at the control rate, see
        :meth:`FingerController.update`), sent in one call.
        """
        c, body = self.world.client_id, self.robot.body_id
        movable, every = self._movable, self.config.model_update_every
        if self.fingers.n_joints:
            self._update_fingers()
        observed_states, self._states = self._states, None
        for k in range(self.substeps):
            # at k = 0 observe()'s read is still the state (no physics step since)
            states = observed_states if k == 0 and observed_states is not None else \
                p.getJointStates(body, movable, physicsClientId=c)
            q = [s[0] for s in states]
            if k % every == 0:  # always at k = 0: the new command takes effect now
                cached = self._jacobian
                self.controller.update_model(
                    q, cached[1] if cached is not None and cached[0] == q else None)
                self._compose()
            # tau = W [q0, qd0, q1, qd1, ...] + b
            qv = self._qv  # [q0, qd0, q1, qd1, ...], filled in place
            qv[0::2] = q
            qv[1::2] = [s[1] for s in states]
            tau = self._w @ qv
            tau += self._bias
            p.setJointMotorControlArray(
                body, movable, p.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=c
            )
            self.world.step()
        self._contacts = None
        self._observed = None
        self._jacobian = None
        self.t += self.dt

    def _update_fingers(self) -> None:
        """Advance the finger DS (once per control period; step() then recomposes)."""
        if self._observed is not None:  # observe() ran since the last physics step
            x, q_fingers = self._observed
        else:
            x, _ = self._grasp_pose()
            states = p.getJointStates(
                self.robot.body_id, self._finger_joints, physicsClientId=self.world.client_id
            )
            q_fingers = np.array([s[0] for s in states])
        distance = math.inf if self.attractor is None else norm(x - self.attractor)
        self.fingers.update(self.dt, distance, self.contacts(), q_fingers)

    def _compose(self) -> None:
        """Fill ``W`` and ``b`` of the per-step torque law from the controller and fingers."""
        n_arm, fcfg = 7, self.fingers.config
        self._w[:n_arm, 1 : 2 * n_arm : 2] = self.controller.velocity_gain
        self._bias[:n_arm] = self.controller.bias
        self._bias[n_arm:] = (
            self.controller.gravity[n_arm:] + fcfg.stiffness * self.fingers.targets
        )

    def close(self) -> None:
        """Close the world's physics client."""
        self.world.close()

    # -- accessors for sensing and logging ---------------------------------------------
    def contacts(self) -> list[Contact]:
        """Tactile contacts now (read once per control period, then cached)."""
        if self._contacts is None:
            self._contacts = self.tactile.read()
        return self._contacts

    def link_poses(self) -> dict[str, tuple[tuple[float, ...], tuple[float, ...]]]:
        """World poses of all robot links, by name (see :meth:`World.link_world_poses`)."""
        return self.world.link_world_poses()

    # -- internals -----------------------------------------------------------------------
    def _grasp_pose(self) -> tuple[np.ndarray, tuple[float, ...]]:
        state = p.getLinkState(
            self.robot.body_id, self.robot.grasp_link, computeForwardKinematics=1,
            physicsClientId=self.world.client_id,
        )
        rot = np.array(p.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        return np.array(state[4]) + rot @ self._offset, state[5]

    def _reset_joints(self, q: np.ndarray) -> None:
        c, body = self.world.client_id, self.robot.body_id
        self._states = None
        for joint, value in zip(self._movable, q):
            p.resetJointState(body, joint, float(value), 0.0, physicsClientId=c)

    def _inverse_kinematics(self, x0: np.ndarray) -> np.ndarray:
        """Arm angles putting the grasp point at ``x0`` with the target palm orientation."""
        c, body, robot = self.world.client_id, self.robot.body_id, self.robot
        target = self.config.controller.orientation
        rot = np.array(p.getMatrixFromQuaternion(target)).reshape(3, 3)
        link_target = (x0 - rot @ self._offset).tolist()
        lower, upper = [], []
        for j in self._movable:
            info = p.getJointInfo(body, j, physicsClientId=c)
            lower.append(info[8])
            upper.append(info[9])
        ranges = [u - lo for lo, u in zip(lower, upper)]
        rest = list(robot.rest_posture) + list(robot.finger_open)
        q = np.array(rest)
        for _ in range(self.config.ik_iterations):
            solution = p.calculateInverseKinematics(
                body, robot.grasp_link, link_target, list(target),
                lowerLimits=lower, upperLimits=upper, jointRanges=ranges, restPoses=rest,
                maxNumIterations=100, residualThreshold=1e-6, physicsClientId=c,
            )
            q[:7] = solution[:7]
            self._reset_joints(q)
        error = float(np.linalg.norm(self._grasp_pose()[0] - x0))
        if error > 0.01:
            raise ValueError(
                f"reset: x0={np.round(x0, 3).tolist()} is not reachable with the palm at "
                f"orientation {list(target)} (IK error {error:.3f} m)"
            )
        return q[:7]
