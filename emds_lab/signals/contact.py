"""Collisions from a force signal, and the s-sources of Experiment 2 built on them.

Only the sensed force is used (the wrist force-torque reading of
:attr:`emds_lab.types.Observation.wrench`, world frame, the end effector's weight removed),
never the simulator's contact lists, so the same code runs on a real sensor stream.

Collision detector
    ``|F|`` (optionally low-pass filtered) above ``on_threshold`` for ``debounce``
    consecutive samples starts a collision (an *onset*); it ends when ``|F|`` falls below
    ``off_threshold`` (< on_threshold: hysteresis) for ``debounce`` samples.

Signals
    ``contact_timer`` (:class:`ContactTimerSignal`), shape (1,): seconds since the last
    collision onset; ``before_first`` (default 100 s, a constant) before the first one.

    ``contact_angle`` (:class:`ContactAngleSignal`), shape (2,): (seconds since the last
    onset, angle of the last contact force). The angle is measured in the horizontal plane,
    from the *backward* direction of travel ``-v`` to the horizontal contact force ``F``
    (the force the obstacle applies to the probe), counter-clockwise seen from above
    (z up) positive, in (-pi, pi], plus ``offset`` (a mis-calibrated sensor: the paper's
    is about 0.4 rad), wrapped again. So a frontal collision reads 0 (+ offset); an
    obstacle on the *left* of the direction of travel pushes the probe to the right and
    reads a *positive* angle, one on the right a negative angle. ``v`` is the measured
    velocity at the last sample before the force rose above ``off_threshold`` (free
    motion, before the contact perturbed it). Before the first collision the signal is
    ``(before_first, no_contact_angle)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from emds_lab.types import Belief, Observation

__all__ = ["CollisionDetector", "ContactAngleSignal", "ContactTimerSignal", "contact_angle"]


@dataclass
class CollisionDetector:
    """Threshold + hysteresis + debounce on the force magnitude.

    Parameters
    ----------
    on_threshold : float
        Force (N) above which a collision starts. The passive DS controller pushes with at
        most about 9 N; free motion reads below about 0.1 N on the probe.
    off_threshold : float
        Force (N) below which it ends; ``0 <= off_threshold < on_threshold``.
    debounce : int
        Consecutive samples needed to switch either way (>= 1).
    smoothing : float
        Exponential low-pass factor in [0, 1) applied to the force vector (0: none).
    horizontal_only : bool
        Use only the horizontal force components (ignore pushes from above or below).

    Attributes
    ----------
    in_contact : bool
    onset : bool
        True on the sample where a collision was confirmed.
    last_onset_t : float or None
    onset_force : array, shape (3,) or None
        (Filtered) force at the last onset.
    onset_velocity : array, shape (3,) or None
        Velocity at the last free-motion sample before the last onset.
    n_onsets : int
    """

    on_threshold: float = 1.0
    off_threshold: float = 0.4
    debounce: int = 2
    smoothing: float = 0.0
    horizontal_only: bool = False

    def __post_init__(self) -> None:
        if not 0.0 <= self.off_threshold < self.on_threshold:
            raise ValueError(
                f"detector: need 0 <= off_threshold < on_threshold (N), got "
                f"off_threshold={self.off_threshold}, on_threshold={self.on_threshold}"
            )
        if int(self.debounce) < 1:
            raise ValueError(f"detector.debounce must be >= 1 sample, got {self.debounce}")
        if not 0.0 <= self.smoothing < 1.0:
            raise ValueError(f"detector.smoothing must lie in [0, 1), got {self.smoothing}")
        self.reset()

    def reset(self) -> None:
        """Forget every collision."""
        self.in_contact = False
        self.onset = False
        self.last_onset_t: float | None = None
        self.onset_force: np.ndarray | None = None
        self.onset_velocity: np.ndarray | None = None
        self.n_onsets = 0
        self._count = 0
        self._force: np.ndarray | None = None
        self._free_velocity: np.ndarray | None = None

    def update(self, t: float, force: np.ndarray, velocity: np.ndarray | None = None) -> bool:
        """Feed one sample; return whether a collision is in progress.

        Parameters
        ----------
        t : float
            Time of the sample (s).
        force : array, shape (3,)
            Sensed force (N), world frame.
        velocity : array, shape (3,), optional
            Measured velocity at that sample (for the direction of travel).
        """
        f = np.asarray(force, dtype=float).reshape(-1)[:3].copy()
        if self.horizontal_only:
            f[2] = 0.0
        a = self.smoothing
        self._force = f if (self._force is None or a == 0.0) else a * self._force + (1 - a) * f
        magnitude = float(np.linalg.norm(self._force))
        if velocity is not None and magnitude < self.off_threshold and not self.in_contact:
            self._free_velocity = np.asarray(velocity, dtype=float).reshape(-1)[:3].copy()
        self.onset = False
        switching = magnitude > self.on_threshold if not self.in_contact \
            else magnitude < self.off_threshold
        self._count = self._count + 1 if switching else 0
        if self._count >= int(self.debounce):
            self._count = 0
            self.in_contact = not self.in_contact
            if self.in_contact:
                self.onset = True
                self.n_onsets += 1
                self.last_onset_t = float(t)
                self.onset_force = self._force.copy()
                self.onset_velocity = None if self._free_velocity is None \
                    else self._free_velocity.copy()
        return self.in_contact

    @property
    def force(self) -> np.ndarray:
        """The (filtered) force of the last sample, shape (3,)."""
        return np.zeros(3) if self._force is None else self._force.copy()


def contact_angle(force: np.ndarray, velocity: np.ndarray) -> float:
    """Signed horizontal angle from ``-velocity`` to ``force`` (module docstring), radians.

    Parameters
    ----------
    force, velocity : array, shape (3,) (or (2,))

    Returns
    -------
    float in (-pi, pi]; 0 when either horizontal part is (nearly) zero.
    """
    fx, fy = float(force[0]), float(force[1])
    bx, by = -float(velocity[0]), -float(velocity[1])
    if math.hypot(fx, fy) < 1e-9 or math.hypot(bx, by) < 1e-9:
        return 0.0
    return math.atan2(bx * fy - by * fx, bx * fx + by * fy)


def _wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


def _force_of(observation: Observation) -> np.ndarray:
    if observation.wrench is None:
        raise ValueError(
            "contact signals need the wrist force-torque reading: Observation.wrench is None "
            "(set plant.plant.read_wrench: true and use a plant with a force sensor)"
        )
    return np.asarray(observation.wrench, dtype=float)[:3]


class ContactTimerSignal:
    """s = seconds since the last collision onset, shape (1,) (module docstring).

    Parameters
    ----------
    before_first : float
        Value of s before the first collision (s).
    on_threshold, off_threshold, debounce, smoothing, horizontal_only
        The :class:`CollisionDetector`'s parameters.
    """

    dim = 1

    def __init__(self, before_first: float = 100.0, on_threshold: float = 1.0,
                 off_threshold: float = 0.4, debounce: int = 2, smoothing: float = 0.0,
                 horizontal_only: bool = False) -> None:
        if before_first < 0:
            raise ValueError(f"signal.before_first must be >= 0 s, got {before_first}")
        self.before_first = float(before_first)
        self.detector = CollisionDetector(on_threshold, off_threshold, debounce, smoothing,
                                          horizontal_only)

    def reset(self) -> None:
        self.detector.reset()

    @property
    def in_contact(self) -> bool:
        return self.detector.in_contact

    def elapsed(self, t: float) -> float:
        """Seconds since the last onset, or ``before_first``."""
        last = self.detector.last_onset_t
        return self.before_first if last is None else float(t) - last

    def update(self, t: float, observation: Observation, belief: Belief | None = None
               ) -> np.ndarray:
        self.detector.update(t, _force_of(observation), observation.xdot)
        return np.array([self.elapsed(t)])


class ContactAngleSignal(ContactTimerSignal):
    """s = (seconds since the last onset, angle of the last contact force), shape (2,).

    Parameters
    ----------
    offset : float
        Added to the measured angle (rad), then wrapped to (-pi, pi]: reproduces a
        mis-calibrated sensor (the paper's: about 0.4 rad).
    no_contact_angle : float
        Angle reported before the first collision (rad).
    before_first, on_threshold, off_threshold, debounce, smoothing, horizontal_only
        See :class:`ContactTimerSignal`.
    """

    dim = 2

    def __init__(self, offset: float = 0.0, no_contact_angle: float = 0.0,
                 before_first: float = 100.0, on_threshold: float = 1.0,
                 off_threshold: float = 0.4, debounce: int = 2, smoothing: float = 0.0,
                 horizontal_only: bool = True) -> None:
        super().__init__(before_first, on_threshold, off_threshold, debounce, smoothing,
                         horizontal_only)
        self.offset = float(offset)
        self.no_contact_angle = float(no_contact_angle)
        self.angle = self.no_contact_angle

    def reset(self) -> None:
        super().reset()
        self.angle = self.no_contact_angle

    def update(self, t: float, observation: Observation, belief: Belief | None = None
               ) -> np.ndarray:
        det = self.detector
        det.update(t, _force_of(observation), observation.xdot)
        if det.onset:
            velocity = det.onset_velocity if det.onset_velocity is not None else observation.xdot
            self.angle = _wrap(contact_angle(det.onset_force, velocity) + self.offset)
        return np.array([self.elapsed(t), self.angle])
