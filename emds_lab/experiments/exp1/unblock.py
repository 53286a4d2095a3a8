"""Un-blocking: lift the hand when it presses on the object and no longer moves.

A hand that touches the object, stands still and is not at its attractor is blocked: the
dynamics push it towards an estimate the object's surface keeps it from, the contacts do
not change, so the particle filter learns nothing new (it skips repeated static
measurements) and ``s`` and ``h`` stay where they are. The paper's contact controller keeps
the hand moving to gather new contacts; here the task does it with one rule
(:class:`LiftWhenBlocked`): when, over the last ``window_s``, the grasp point moved less
than ``still_m`` while touching without holding anything between its fingers, and either
the dynamics still search (h < 1/2: standing still teaches the filter nothing, even at the
attractor) or the hand is farther than ``tolerance`` from the attractor, the attractor is
raised by ``lift_m`` above the higher of itself and the hand (a hand stuck on top of the
object climbs too) until the hand stands there, over the estimate (or ``max_lift_s``
passed). The hand then comes down onto the estimate again from above: new contacts (or
none where the filter expected some) move the estimate, and a wrist that has turned in the
meantime (:mod:`.wrist`) straddles the object.

Pure Python and numpy; the task feeds it every control step.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from emds_lab.vec import norm as _norm


class LiftWhenBlocked:
    """The rule of the module doc, as a small state machine.

    Parameters
    ----------
    window_s : float
        How long (s) the hand must have stood still.
    still_m : float
        It stood still if its grasp point moved less than this (m, largest extent of the
        path along any axis) over the window.
    lift_m : float
        How far (m) the attractor is raised.
    max_lift_s : float
        A lift ends after this long (s) even if the hand did not get up there.
    tolerance : float
        The hand is at its attractor (not blocked) within this distance (m).

    Attributes
    ----------
    lifting : bool
        The attractor is raised now.
    n_lifts : int
        Lifts started since :meth:`reset`.
    """

    def __init__(self, window_s: float = 1.0, still_m: float = 0.005, lift_m: float = 0.08,
                 max_lift_s: float = 2.0, tolerance: float = 0.015) -> None:
        for key, value in (("window_s", window_s), ("still_m", still_m), ("lift_m", lift_m),
                           ("max_lift_s", max_lift_s), ("tolerance", tolerance)):
            if not value > 0.0:
                raise ValueError(f"task.unblock.{key} must be > 0, got {value!r}")
        self.window_s = float(window_s)
        self.still_m = float(still_m)
        self.lift_m = float(lift_m)
        self.max_lift_s = float(max_lift_s)
        self.tolerance = float(tolerance)
        self.reset()

    def reset(self) -> None:
        """Forget the path and end any lift."""
        self._path: deque[tuple[float, np.ndarray]] = deque()
        self.lifting = False
        self.n_lifts = 0
        self._lift_start = 0.0
        self._lift_z = 0.0

    def blocked(self, t: float, x: np.ndarray, touching: bool, to_attractor: float,
                holding: bool, searching: bool = False) -> bool:
        """Record the grasp point ``x`` (shape (3,)) at time ``t`` and say whether the hand
        is blocked now (the module doc's condition)."""
        self._path.append((float(t), np.array(x[:3], dtype=float)))
        while self._path and self._path[0][0] < t - self.window_s - 1e-9:
            self._path.popleft()
        if not touching or holding or not (searching or to_attractor > self.tolerance):
            return False
        if self._path[-1][0] - self._path[0][0] < self.window_s - 1e-9:
            return False
        points = np.array([p for _, p in self._path])
        return float(np.ptp(points, axis=0).max()) < self.still_m

    def update(self, t: float, x: np.ndarray, attractor: np.ndarray, touching: bool,
               holding: bool, searching: bool = False) -> float:
        """How far (m) to raise the attractor now (0 unless lifting).

        A lift raises the attractor to ``lift_m`` above the higher of itself and the grasp
        point, and ends once the grasp point is within ``tolerance`` of the raised attractor
        (it then stands above the estimate, and comes down onto it) or after
        ``max_lift_s``.

        Parameters
        ----------
        t : float
            Time (s).
        x : array, shape (3,)
            The grasp point.
        attractor : array, shape (3,)
            The attractor without a lift.
        touching : bool
            A tactile link senses a contact.
        holding : bool
            The hand holds something with its fingers (no lift then: the grasp may be
            right even while h is low).
        searching : bool
            The dynamics search (h < 1/2): a hand standing still in contact learns
            nothing, even at its attractor, so it is lifted then too.
        """
        x = np.asarray(x, dtype=float)[:3]
        attractor = np.asarray(attractor, dtype=float)[:3]
        if self.lifting:
            raise_m = max(0.0, self._lift_z - float(attractor[2]))
            raised = attractor + np.array([0.0, 0.0, raise_m])
            there = _norm(x - raised) <= self.tolerance
            if there or t - self._lift_start >= self.max_lift_s:
                self.lifting = False
                self._path.clear()
                return 0.0
            return raise_m
        to_attractor = _norm(x - attractor)
        if self.blocked(t, x, touching, to_attractor, holding, searching):
            self.lifting = True
            self.n_lifts += 1
            self._lift_start = float(t)
            self._lift_z = max(float(attractor[2]), float(x[2])) + self.lift_m
            self._path.clear()
            return self._lift_z - float(attractor[2])
        return 0.0
