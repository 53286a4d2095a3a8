"""Finger DS coupled to the arm, with compliant closing (stop pressing at contact).

The hand's closure ``c`` in [0, 1] (0 open, 1 closed; every finger joint at
``open + c (closed - open)``) follows a first-order DS whose target grows as
the grasp point nears the attractor (the arm-hand coupling of Shukla &
Billard 2012)::

    c*(d) = c_max / (1 + exp((d - d_0) / w))          (logistic in the distance d)
    dc/dt = clip(rate (c*(d) - c), -max_rate, max_rate)

Compliance: when a phalanx senses a contact, the joints that move it (the
finger's joints up to and including that phalanx's joint) stop closing:
their target is latched at the position they had when the contact appeared
(opening is still allowed). Joints further out keep closing, so a finger
touching with its proximal phalanx wraps its distal one around the object.
The joints are driven by a PD torque plus gravity compensation computed
every physics step; the targets change at the control rate and are kept
within ``max_torque / stiffness`` of the joint positions, so the stiffness
torque never exceeds ``max_torque`` (checked at the control rate: between
updates a blocked finger cannot move, so neither can its torque).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from emds_lab.sim.robot import RobotHandle
from emds_lab.types import Contact


@dataclass
class FingerConfig:
    """Parameters of :class:`FingerController` (the ``fingers`` config keys).

    Attributes
    ----------
    closure_distance : float
        d_0: distance (m) from grasp point to attractor at which the closure
        target is half of ``max_closure``.
    closure_width : float
        w: width of the logistic (m).
    max_closure : float
        c_max in [0, 1].
    rate : float
        Gain of the closure DS (1/s).
    max_rate : float
        Largest closure speed (1/s).
    stiffness : float
        PD stiffness of the finger joints (N m/rad).
    damping : float
        PD damping (N m s/rad); must stay below about 2 I / dt for the
        distal phalanx (I ~ 1.6e-5 kg m^2): 0.004 is safe at 1 ms.
    max_torque : float
        Torque limit of each finger joint (N m); bounds the contact force.
    """

    closure_distance: float = 0.02
    closure_width: float = 0.006
    max_closure: float = 1.0
    rate: float = 5.0
    max_rate: float = 0.8
    stiffness: float = 0.5
    damping: float = 0.004
    max_torque: float = 0.3

    def __post_init__(self) -> None:
        if self.closure_width <= 0.0:
            raise ValueError(f"fingers.closure_width must be > 0 m, got {self.closure_width}")
        if not 0.0 <= self.max_closure <= 1.0:
            raise ValueError(f"fingers.max_closure must be in [0, 1], got {self.max_closure}")
        for key in ("rate", "max_rate", "stiffness", "damping", "max_torque"):
            if getattr(self, key) < 0.0:
                raise ValueError(f"fingers.{key} must be >= 0, got {getattr(self, key)}")


def closure_target(distance: float, config: FingerConfig) -> float:
    """c*(d): the closure the fingers head for at distance ``d`` (m) from the attractor."""
    z = (distance - config.closure_distance) / config.closure_width
    if z > 50.0:
        return 0.0
    return config.max_closure / (1.0 + math.exp(z))


class FingerController:
    """Closure DS and compliant PD torques for the hand's fingers.

    Parameters
    ----------
    robot : RobotHandle
    config : FingerConfig

    Attributes
    ----------
    closure : float
        Current closure state c.
    targets : array, shape (n_finger_joints,)
        Current joint targets (after contact latching).
    frozen : array of bool, shape (n_finger_joints,)
        Joints that stopped closing because of a contact.
    """

    def __init__(self, robot: RobotHandle, config: FingerConfig | None = None):
        self.robot = robot
        self.config = config or FingerConfig()
        self._open = np.asarray(robot.finger_open, dtype=float)
        self._span = np.asarray(robot.finger_closed, dtype=float) - self._open
        # link index -> the finger-joint slots (0..n-1) that move that link
        self._moved_by: dict[int, list[int]] = {}
        slot = 0
        for finger in robot.fingers:
            for k, joint in enumerate(finger):
                self._moved_by[joint] = list(range(slot - k, slot + 1))
                slot += 1
        self._names = {name: idx for name, idx in robot.tactile_links.items()}
        self.reset()

    @property
    def n_joints(self) -> int:
        return len(self._open)

    def reset(self) -> None:
        """Open the hand (closure 0, nothing frozen)."""
        self.closure = 0.0
        self.targets = self._open.copy()
        self.frozen = np.zeros(self.n_joints, dtype=bool)
        self._latched = self._open.copy()

    def update(
        self, dt: float, distance: float, contacts: Iterable[Contact], q_fingers: np.ndarray
    ) -> None:
        """Advance the closure DS by ``dt`` and recompute the joint targets.

        Parameters
        ----------
        dt : float
            Control period (s).
        distance : float
            Distance from the grasp point to the attractor (m); ``inf`` when
            there is no attractor.
        contacts : iterable of Contact
            The tactile contacts sensed now.
        q_fingers : array, shape (n_finger_joints,)
            Current finger joint positions.
        """
        cfg = self.config
        if self.n_joints == 0:
            return
        target = closure_target(distance, cfg)
        rate = min(cfg.max_rate, max(-cfg.max_rate, cfg.rate * (target - self.closure)))
        self.closure = min(1.0, max(0.0, self.closure + rate * dt))
        touching = np.zeros(self.n_joints, dtype=bool)
        for contact in contacts:
            slots = self._moved_by.get(self._names.get(contact.link, -1))
            if slots:
                touching[slots] = True
        newly = touching & ~self.frozen
        self._latched[newly] = q_fingers[newly]
        self.frozen = touching
        nominal = self._open + self.closure * self._span
        targets = np.where(self.frozen, np.minimum(nominal, self._latched), nominal)
        # torque limit on the stiffness term: |k (target - q)| <= max_torque
        reach = cfg.max_torque / cfg.stiffness if cfg.stiffness > 0.0 else 0.0
        # np.clip, without its dispatch (the same values for finite inputs)
        self.targets = np.minimum(np.maximum(targets, q_fingers - reach), q_fingers + reach)

    def torque(self, q: np.ndarray, qd: np.ndarray, gravity: np.ndarray) -> np.ndarray:
        """PD + gravity torques of the finger joints, clipped at ``max_torque``.

        The plant folds the same law into its per-step matrix (without the
        clip, which the target limit of :meth:`update` makes redundant); this
        method is the reference form.

        Parameters
        ----------
        q, qd, gravity : array, shape (n_finger_joints,)

        Returns
        -------
        array, shape (n_finger_joints,)
        """
        cfg = self.config
        tau = gravity + cfg.stiffness * (self.targets - q) - cfg.damping * qd
        return np.clip(tau, -cfg.max_torque, cfg.max_torque)
