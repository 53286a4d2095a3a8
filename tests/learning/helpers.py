"""Helpers shared by the learning tests."""

import numpy as np

HOLDOUT = [1, 4, 7, 10]


def circle_starts(n: int, radius: float = 1.0, phase: float = 0.1, dim: int = 2) -> np.ndarray:
    """n start points on a circle (d = 2) or a wavy ring (d = 3)."""
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False) + phase
    starts = np.zeros((n, dim))
    starts[:, 0], starts[:, 1] = radius * np.cos(ang), radius * np.sin(ang)
    if dim == 3:
        starts[:, 2] = 0.5 * radius * np.sin(2 * ang)
    return starts
