"""Component builders of Experiment 1 (named by ``_target_`` in its schemas)."""

from __future__ import annotations

from emds_lab.ds import Modulation
from emds_lab.ds.approach import ApproachFromAboveMap


def approach_modulation(clearance: float = 0.08, climb_band: float = 0.03,
                        descent_radius: float = 0.01, descent_band: float = 0.02,
                        radius: float = 0.4, inner_radius: float = 0.3,
                        identity_radius: float = 0.005,
                        relative_to_attractor: bool = True) -> Modulation:
    """The grasp approach from above (:class:`~emds_lab.ds.approach.ApproachFromAboveMap`)."""
    reshaping = ApproachFromAboveMap(clearance, climb_band, descent_radius, descent_band,
                                     radius, inner_radius)
    return Modulation(reshaping, identity_radius=identity_radius,
                      relative_to_attractor=relative_to_attractor)
