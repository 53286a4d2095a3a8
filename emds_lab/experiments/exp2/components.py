"""Builders of Experiment 2's model parts from plain YAML values (see components.py).

``over_obstacle_modulation``  (modulation=exp2a_over): the Exp. 2a "go over" reshaping.
``deflected_od``              (od=exp2b_lateral): the Exp. 2b OD, turned by -alpha centrally.
``lateral_modulation``        (modulation=exp2b_lateral): the opposite field, R_z(2 alpha).
"""

from __future__ import annotations

import numpy as np

from emds_lab.ds import BumpLocality, LinearDS, Modulation, ProgrammedMap
from emds_lab.ds.obstacle_maps import DeflectedLinearDS, OverObstacleMap, PathLocality


def over_obstacle_modulation(start, target, z_safe: float, climb_angle_deg: float = 110.0,
                             band: float = 0.05, A: float = 1.0, max_speed: float = 0.07,
                             target_clearance: float = 0.08, behind: float = 0.15,
                             lateral: float = 0.2, fade: float = 0.05,
                             identity_radius: float = 0.03) -> Modulation:
    """Modulation with :class:`~emds_lab.ds.obstacle_maps.OverObstacleMap`.

    ``A`` and ``max_speed`` must be those of the OD (the map reads the OD's heading).
    """
    od = LinearDS(float(A) * np.eye(3), target, max_speed=max_speed)
    locality = PathLocality(start, target, target_clearance, behind, lateral, fade)
    reshaping = OverObstacleMap(od, locality, z_safe, np.deg2rad(climb_angle_deg), band)
    return Modulation(reshaping, identity_radius=identity_radius)


def _region(region: dict) -> BumpLocality:
    try:
        return BumpLocality(region["center"], region["radius"], region.get("inner_radius", 0.0))
    except KeyError as err:
        raise ValueError(f"region needs 'center' (3 numbers) and 'radius' (m); missing {err}") \
            from None


def deflected_od(A: float, attractor, alpha_deg: float, region: dict,
                 max_speed: float | None = 0.07) -> DeflectedLinearDS:
    """Linear reaching turned by ``-alpha`` (clockwise seen from above) in ``region``."""
    return DeflectedLinearDS(float(A) * np.eye(3), attractor, -np.deg2rad(alpha_deg),
                             _region(region), max_speed=max_speed)


def lateral_modulation(alpha_deg: float, region: dict) -> Modulation:
    """``R_z(2 alpha l(x))``: with :func:`deflected_od`, heading ``-alpha + 2 alpha h``."""
    return Modulation(ProgrammedMap(3, 2.0 * np.deg2rad(alpha_deg), _region(region),
                                    axis=[0.0, 0.0, 1.0]))
