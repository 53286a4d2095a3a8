"""Programmed s-sources: the external signal as a function of time only.

These drive the paper's Fig. 1 examples. Each implements :class:`emds_lab.types.Signal`
(``update(t, observation, belief) -> s`` with s of shape (1,)).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from emds_lab.ds.locality import smoothstep
from emds_lab.types import Belief, Observation


class TimeProfile(ABC):
    """Base class: ``s = value(t)``; subclasses implement :meth:`value`."""

    dim = 1

    def reset(self) -> None:
        pass

    @abstractmethod
    def value(self, t: float) -> float:
        """s at time t."""

    def update(
        self, t: float, observation: Observation | None = None, belief: Belief | None = None
    ) -> np.ndarray:
        return np.array([self.value(float(t))])


class ConstantSignal(TimeProfile):
    """s(t) = value."""

    def __init__(self, value: float = 0.0) -> None:
        self.s = float(value)

    def value(self, t: float) -> float:
        return self.s


class StepSignal(TimeProfile):
    """s jumps from ``low`` to ``high`` at ``t_step``."""

    def __init__(self, t_step: float, low: float = 0.0, high: float = 1.0) -> None:
        self.t_step, self.low, self.high = float(t_step), float(low), float(high)

    def value(self, t: float) -> float:
        return self.high if t >= self.t_step else self.low


class _Transition(TimeProfile):
    def __init__(self, t0: float, t1: float, low: float = 0.0, high: float = 1.0) -> None:
        if not t1 > t0:
            raise ValueError(f"signal needs t0 < t1, got t0={t0}, t1={t1}")
        self.t0, self.t1, self.low, self.high = float(t0), float(t1), float(low), float(high)

    @abstractmethod
    def _shape(self, u: float) -> float:
        """Transition shape on the normalised time u (0 at t0, 1 at t1)."""

    def value(self, t: float) -> float:
        u = (t - self.t0) / (self.t1 - self.t0)
        return self.low + (self.high - self.low) * self._shape(u)


class RampSignal(_Transition):
    """Linear ramp from ``low`` at ``t0`` to ``high`` at ``t1``."""

    def _shape(self, u: float) -> float:
        return float(np.clip(u, 0.0, 1.0))


class SmoothStepSignal(_Transition):
    """C1 smoothstep from ``low`` at ``t0`` to ``high`` at ``t1``."""

    def _shape(self, u: float) -> float:
        return float(smoothstep(np.asarray(u)))


class TableSignal(TimeProfile):
    """Piecewise-linear table (t_i, s_i), constant beyond its ends."""

    def __init__(self, t: list[float], s: list[float]) -> None:
        self.t = np.asarray(t, dtype=float).reshape(-1)
        self.s = np.asarray(s, dtype=float).reshape(-1)
        if self.t.size < 2 or self.t.size != self.s.size:
            raise ValueError(
                f"signal table needs >= 2 points and equal lengths, got "
                f"{self.t.size} times and {self.s.size} values"
            )
        if np.any(np.diff(self.t) <= 0):
            raise ValueError(
                f"signal table times must be strictly increasing, got {self.t.tolist()}"
            )

    def value(self, t: float) -> float:
        return float(np.interp(t, self.t, self.s))
