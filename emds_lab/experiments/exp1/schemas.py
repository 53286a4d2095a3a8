"""Config schemas of Experiment 1 (search and grasp by touch).

Registered in the ConfigStore (``<option>_schema``) and in :data:`~emds_lab.tasks.schemas.SCHEMAS`
on import (``emds_lab.experiments.exp1`` imports this module).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Optional

from hydra_zen import builds

from emds_lab.estimation.config import ParticleFilterConfig
from emds_lab.tasks.checks import COUNT, NONNEG, NUMBER, POSITIVE, Check, each, ge, one_of
from emds_lab.tasks.limits import BYTES_PER_POSE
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
    _checks_: ClassVar[dict[str, Check]] = {
        "clearance": NONNEG, "climb_band": POSITIVE, "descent_radius": NONNEG,
        "descent_band": POSITIVE, "radius": POSITIVE, "inner_radius": NONNEG,
        "identity_radius": NONNEG}


@dataclass
class PFCovarianceSignalConf:
    _target_: str = "emds_lab.signals.pf_covariance.PFCovarianceSignal"
    norm: str = "max_eig"
    scale: float = 0.05773502691896258  # 0.1 / sqrt(3): the prior's 1-sigma
    _checks_: ClassVar[dict[str, Check]] = {
        "norm": one_of("max_eig", "trace_sqrt", "fro"), "scale": POSITIVE}


#: contacts lower than this above the table top (m) are the table's (``table_margin``)
TABLE_MARGIN = 0.005


# The filter's parameters live in ParticleFilterConfig (emds_lab.estimation.config); the
# schema is derived from it (hydra-zen reads the fields, their types and defaults), plus
# what only the builder takes. ``ignore_contacts_below_z`` is set from ``table_margin``.
@dataclass
class ParticleFilterConf(builds(ParticleFilterConfig, populate_full_signature=True,
                                zen_exclude=("ignore_contacts_below_z", "likelihood"))):
    _target_: str = "emds_lab.experiments.exp1.search_grasp.particle_filter"
    table_margin: Optional[float] = TABLE_MARGIN
    measurement: str = "field"  # field | live (emds_lab.sim.clone_field.MEASUREMENTS)
    # keys of LikelihoodParams and of emds_lab.sim.clone.CloneConfig, which hold their
    # defaults (frozen dataclasses, so checked by name and type in validate, see _checked_as_)
    likelihood: dict[str, Any] = field(default_factory=dict)
    clone: dict[str, Any] = field(default_factory=dict)
    _checked_as_: ClassVar[dict[str, str]] = {
        "likelihood": "emds_lab.estimation.likelihood.LikelihoodParams",
        "clone": "emds_lab.sim.clone.CloneConfig",
    }
    # memory per particle and per recovery candidate (emds_lab.tasks.limits.check_memory)
    _memory_: ClassVar[dict[str, int]] = {"n_particles": BYTES_PER_POSE,
                                          "recovery_candidates": BYTES_PER_POSE}
    # finer grids outgrow the memory limit: the distance field has (size / spacing)^3
    # nodes, a link's ray grid (size / spacing)^2 rays
    _checks_: ClassVar[dict[str, Check]] = {"n_particles": COUNT,
                                            "clone.field_spacing": ge(0.002),
                                            "clone.sample_spacing": ge(0.001)}
    _needs_: ClassVar[dict[str, str]] = {"contacts": "tactile contacts"}


@dataclass
class UnblockConf:
    """``task.unblock``: :class:`~emds_lab.experiments.exp1.unblock.LiftWhenBlocked`.

    Where the values come from (README, Experiment 1): a hand moving freely near its
    attractor moves at A d = 2 x 1.5 cm/s = 3 cm/s or more, so less than 5 mm in 1 s while
    farther than 1.5 cm from the attractor is standing still; 8 cm is the approach's
    clearance (the fingertips 5 cm below the grasp point then clear the object's top,
    3 cm above the grasp height); 2 s is twice the time of an 8-cm climb at the 7 cm/s cap.
    """

    enabled: bool = True
    window_s: float = 1.0
    still_m: float = 0.005
    lift_m: float = 0.08
    max_lift_s: float = 2.0
    _checks_: ClassVar[dict[str, Check]] = {
        "window_s": POSITIVE, "still_m": POSITIVE, "lift_m": POSITIVE, "max_lift_s": POSITIVE}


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
    wrist_near: float = 0.05  # the hand's half span (fingers 5.2 cm from its axis)
    wrist_far: float = 0.15  # 10 cm more: 1.4 s at 7 cm/s, >> the wrist's 0.1 s
    unblock: UnblockConf = field(default_factory=UnblockConf)
    _checks_: ClassVar[dict[str, Check]] = {
        "duration": POSITIVE, "x0": each(NUMBER, length=3), "path_every": COUNT,
        "grasp_depth": NONNEG, "tolerance": POSITIVE, "finger_gate": NONNEG,
        "stop_after_grasp": NONNEG, "particles_every": COUNT, "estimate": one_of("mode", "mean"),
        "mode_bandwidth": POSITIVE, "wrist_near": NONNEG, "wrist_far": POSITIVE}


@dataclass
class TeacherConfig:
    """How the scripted teacher of Experiment 1 reads the particles and moves its slider
    (the one place of these parameters: the task's config schema and the teacher use it).

    Attributes
    ----------
    sigma_high : float
        Particle spread (m, 1-sigma along the widest direction) at or above which the
        teacher wants h = 0 (keep searching).
    sigma_low : float
        Spread (m) at or below which the teacher wants h = 1 (grasp).
    lag_s : float
        Time constant (s) of the teacher's hand on the slider.
    noise_std : float
        Std of the slider jitter added to each recorded h.
    sample_period_s : float
        Time between recorded samples (s).
    settle_tol : float
        Samples are kept only where the slider moved less than this over the last
        ``lag_s`` (:func:`~emds_lab.experiments.exp1.teach_hs.settled_samples`).
    """

    sigma_high: float = 0.03
    sigma_low: float = 0.008
    lag_s: float = 0.6
    noise_std: float = 0.05
    sample_period_s: float = 0.1
    settle_tol: float = 0.1
    _checks_: ClassVar[dict[str, Check]] = {
        "sigma_high": POSITIVE, "sigma_low": POSITIVE, "lag_s": NONNEG, "noise_std": NONNEG,
        "sample_period_s": POSITIVE, "settle_tol": NONNEG}

    def __post_init__(self) -> None:
        if not 0.0 < self.sigma_low < self.sigma_high:
            raise ValueError(
                f"teacher: need 0 < sigma_low < sigma_high (m), got "
                f"{self.sigma_low}, {self.sigma_high}"
            )
        if self.lag_s < 0.0 or self.noise_std < 0.0 or self.sample_period_s <= 0.0:
            raise ValueError("teacher: lag_s and noise_std must be >= 0, sample_period_s > 0")


@dataclass
class TeachHsTaskConf(SearchGraspTaskConf):
    _target_: str = "emds_lab.experiments.exp1.teach_hs.TeachHsTask"
    name: str = "teach_hs_exp1"
    teacher: TeacherConfig = field(default_factory=TeacherConfig)
    samples_file: str = "teacher_samples.npz"
    gp: dict[str, Any] = field(default_factory=lambda: {
        "length_scale": 0.15, "signal_std": 1.0, "noise_std": 0.1, "prior_mean": 0.0})
    _checked_as_: ClassVar[dict[str, str]] = {
        "gp": "emds_lab.learning.activation_learning.fit_activation_from_samples"}


for _group, _option, _schema in (
    ("modulation", "exp1_approach", ApproachModulationConf),
    ("signal", "pf_covariance", PFCovarianceSignalConf),
    ("estimator", "particle_filter", ParticleFilterConf),
    ("task", "search_grasp", SearchGraspTaskConf),
    ("task", "teach_hs_exp1", TeachHsTaskConf),
):
    register(_group, _option, _schema)

