"""Builders of Experiment 2's model parts from plain YAML values (see components.py).

``over_obstacle_modulation``  (modulation=exp2a_over): the Exp. 2a "go over" reshaping.
``deflected_od``              (od=exp2b_lateral): the Exp. 2b OD, turned by -alpha centrally.
``lateral_modulation``        (modulation=exp2b_lateral): the opposite field, R_z(2 alpha).
``data_gp_activation``        (hs_model=exp2*_learned): GP h_s from a samples file; a
                              relative name is looked up in ``emds_lab/data`` first.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from emds_lab.ds import BumpLocality, GPActivation, LinearDS, Modulation, ProgrammedMap
from emds_lab.ds.obstacle_maps import DeflectedLinearDS, OverObstacleMap, PathLocality

from .components import load_samples

DATA_DIR = Path(__file__).resolve().parents[1] / "data"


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


def resolve_data_path(name: str) -> Path:
    """An existing path as given, else ``emds_lab/data/<name>``."""
    path = Path(name)
    if path.is_file() or path.is_absolute():
        return path
    return DATA_DIR / name


def data_gp_activation(samples: str, length_scale=1.0, signal_std: float = 1.0,
                       noise_std: float = 0.1, prior_mean: float = 0.0,
                       optimize: bool = False, max_samples: int | None = 400) -> GPActivation:
    """GP h_s fitted on a samples file (.npz arrays ``s``, ``h``), thinned to ``max_samples``."""
    S, H = load_samples(resolve_data_path(samples))
    if max_samples is not None and S.shape[0] > max_samples:
        keep = np.linspace(0, S.shape[0] - 1, int(max_samples)).round().astype(int)
        S, H = S[keep], H[keep]
    return GPActivation(length_scale, signal_std, noise_std, prior_mean, optimize).fit(S, H)
