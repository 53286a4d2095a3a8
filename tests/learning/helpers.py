"""Helpers shared by the learning tests."""

import numpy as np

from emds_lab.ds import LinearDS
from emds_lab.learning import SEDS
from emds_lab.learning._od_base import attractor_from, data_scales

HOLDOUT = [1, 4, 7, 10]

# a stable but badly wrong original dynamics for the curved field (GP-MDS must fix it)
WRONG_OD = LinearDS(np.diag([1.0, 2.0]), np.zeros(2))


def circle_starts(n: int, radius: float = 1.0, phase: float = 0.1, dim: int = 2) -> np.ndarray:
    """n start points on a circle (d = 2) or a wavy ring (d = 3)."""
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False) + phase
    starts = np.zeros((n, dim))
    starts[:, 0], starts[:, 1] = radius * np.cos(ang), radius * np.sin(ang)
    if dim == 3:
        starts[:, 2] = 0.5 * radius * np.sin(2 * ang)
    return starts


#: The contraction margin, in units of 1 / T, of the SEDS fits some GP-MDS scenarios were
#: found on (the default is ``emds_lab.learning.seds.AUTO_MARGIN``).
SCENARIO_MARGIN = 0.3


def scenario_seds(X, V, groups, **kw) -> SEDS:
    """SEDS fitted with the contraction margin ``SCENARIO_MARGIN / T`` (T the
    demonstrations' time scale, as SEDS computes it), other settings ``kw``."""
    _, T = data_scales(X - attractor_from(None, X, groups), V)
    return SEDS(margin=SCENARIO_MARGIN / T, **kw).fit(X, V, groups)
