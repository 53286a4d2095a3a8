"""Small-vector helpers for the per-step path.

A 30-s Experiment-1 trial runs its control loop 3,000 times and its physics 12,000 times;
at those counts numpy's general entry points (argument checks, dispatch) cost more than
the arithmetic on 3- to 13-element vectors. Each helper here gives exactly the bits of
the numpy call it names (the same operations in the same order), only cheaper, so a
trial's trajectory is unchanged (``tests/test_vec.py``).
"""

from __future__ import annotations

import math

import numpy as np


def norm(v: np.ndarray) -> float:
    """``float(np.linalg.norm(v))`` of a 1-D float array: ``sqrt(v . v)``."""
    return math.sqrt(v.dot(v))


def all_finite(v: np.ndarray) -> bool:
    """``bool(np.all(np.isfinite(v)))`` of a small 1-D float array."""
    return all(map(math.isfinite, v.tolist()))
