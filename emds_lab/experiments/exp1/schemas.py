"""Config schemas of Experiment 1 (search and grasp by touch).

Registered in the ConfigStore (``<option>_schema``) and in :data:`~emds_lab.tasks.schemas.SCHEMAS`
on import (``emds_lab.experiments.exp1`` imports this module).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

from emds_lab.tasks.schemas import register


@dataclass
class ApproachModulationConf:
    _target_: str = "emds_lab.experiments.exp1.components.approach_modulation"
    clearance: float = 0.08
    climb_band: float = 0.03
    descent_radius: float = 0.01
    descent_band: float = 0.02
    radius: float = 0.4
    inner_radius: float = 0.3
    identity_radius: float = 0.005
    relative_to_attractor: bool = True


@dataclass
class PFCovarianceSignalConf:
    _target_: str = "emds_lab.signals.pf_covariance.PFCovarianceSignal"
    norm: str = "max_eig"
    scale: float = 0.05773502691896258  # 0.1 / sqrt(3): the prior's 1-sigma


@dataclass
class CloneConf:
    query_distance: float = 0.02
    cull: bool = True
    query: str = "hand_body"
    field_spacing: float = 0.003
    sample_spacing: float = 0.004
    patch_size: float = 0.012


@dataclass
class ParticleFilterConf:
    _target_: str = "emds_lab.experiments.exp1.search_grasp.particle_filter"
    n_particles: int = 300
    nominal_xy: list[float] = field(default_factory=lambda: [0.6, 0.0])
    nominal_yaw: float = 0.0
    prior_half_extent: list[float] = field(default_factory=lambda: [0.1, 0.1, 1.5707963267948966])
    update_period_s: float = 0.2
    ess_threshold: float = 0.5
    resampler: str = "systematic"
    roughening_std: list[float] = field(default_factory=lambda: [0.002, 0.002, 0.02])
    min_force: float = 0.0
    table_margin: Optional[float] = 0.005
    static_joint_tol: float = 1e-4
    move_steps: int = 1
    move_std: list[float] = field(default_factory=lambda: [0.005, 0.005, 0.05])
    recovery_log_likelihood: float = -10.0
    recovery_fraction: float = 0.5
    recovery_candidates: int = 3000
    pose_dof: int = 3
    dz_half_extent: float = 0.02
    dz_roughening_std: float = 0.001
    dz_move_std: float = 0.0025
    measurement: str = "live"
    likelihood: dict[str, Any] = field(default_factory=dict)
    clone: CloneConf = field(default_factory=CloneConf)


@dataclass
class SearchGraspTaskConf:
    _target_: str = "emds_lab.experiments.exp1.search_grasp.SearchGraspTask"
    name: str = "search_grasp"
    duration: float = 30.0
    x0: Optional[list[float]] = None
    path_every: int = 1
    grasp_height: Optional[float] = None
    grasp_depth: float = 0.03
    tolerance: float = 0.015
    finger_gate: float = 0.0
    stop_after_grasp: Optional[float] = None
    particles_every: int = 1
    plot: bool = True
    estimate: str = "mode"
    mode_bandwidth: float = 0.03


@dataclass
class TeacherConf:
    sigma_high: float = 0.03
    sigma_low: float = 0.008
    lag_s: float = 0.6
    noise_std: float = 0.05
    sample_period_s: float = 0.1
    settle_tol: float = 0.1


@dataclass
class TeachHsTaskConf(SearchGraspTaskConf):
    _target_: str = "emds_lab.experiments.exp1.teach_hs.TeachHsTask"
    name: str = "teach_hs_exp1"
    teacher: TeacherConf = field(default_factory=TeacherConf)
    samples_file: str = "teacher_samples.npz"
    gp: dict[str, Any] = field(default_factory=lambda: {
        "length_scale": 0.15, "signal_std": 1.0, "noise_std": 0.1, "prior_mean": 0.0})


for _group, _option, _schema in (
    ("modulation", "exp1_approach", ApproachModulationConf),
    ("signal", "pf_covariance", PFCovarianceSignalConf),
    ("estimator", "particle_filter", ParticleFilterConf),
    ("task", "search_grasp", SearchGraspTaskConf),
    ("task", "teach_hs_exp1", TeachHsTaskConf),
):
    register(_group, _option, _schema)

