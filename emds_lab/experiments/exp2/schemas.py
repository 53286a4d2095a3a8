"""Config schemas of Experiment 2 (contact signals, obstacle dynamics, tasks), registered
in the ConfigStore and in :data:`emds_lab.tasks.schemas.SCHEMAS` by ``_target_``."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Optional

from omegaconf import MISSING

from emds_lab.tasks.checks import COUNT, NONNEG, NUMBER, POSITIVE, UNIT, Check, each, within
from emds_lab.tasks.schemas import register


# --- s-sources ---------------------------------------------------------------------------
# Written out, not derived with hydra-zen from the signal classes: deriving them would import
# numpy (emds_lab.signals.contact) on every start-up, --help included. That they agree with
# the constructors' signatures is tested (tests/tasks/test_schema_signatures.py).
@dataclass
class ContactTimerSignalConf:
    _target_: str = "emds_lab.signals.contact.ContactTimerSignal"
    before_first: float = 100.0  # s before the first collision
    on_threshold: float = 1.0  # N
    off_threshold: float = 0.4  # N
    debounce: int = 2  # samples
    smoothing: float = 0.0
    horizontal_only: bool = False
    _checks_: ClassVar[dict[str, Check]] = {
        "before_first": NONNEG, "on_threshold": POSITIVE, "off_threshold": NONNEG,
        "debounce": COUNT, "smoothing": within(0.0, 1.0, hi_open=True)}
    # what it reads of the plant (emds_lab.tasks.checks.check_pairings)
    _needs_: ClassVar[dict[str, str]] = {"wrench": "wrist force-torque reading"}


@dataclass
class ContactAngleSignalConf(ContactTimerSignalConf):
    _target_: str = "emds_lab.signals.contact.ContactAngleSignal"
    offset: float = 0.0  # rad added to the measured angle (the paper's sensor: ~0.4)
    no_contact_angle: float = 0.0
    horizontal_only: bool = True


# --- dynamics ----------------------------------------------------------------------------
@dataclass
class OverObstacleModulationConf:
    _target_: str = "emds_lab.experiments.exp2.components.over_obstacle_modulation"
    start: list[float] = MISSING
    target: list[float] = MISSING
    z_safe: float = MISSING
    climb_angle_deg: float = 110.0
    band: float = 0.05
    A: float = 1.0
    max_speed: float = 0.07
    target_clearance: float = 0.08
    behind: float = 0.15
    lateral: float = 0.2
    fade: float = 0.05
    identity_radius: float = 0.03
    _checks_: ClassVar[dict[str, Check]] = {
        "band": POSITIVE, "A": POSITIVE, "max_speed": POSITIVE, "target_clearance": NONNEG,
        "behind": NONNEG, "lateral": NONNEG, "fade": NONNEG, "identity_radius": NONNEG,
        "start": each(NUMBER, length=3), "target": each(NUMBER, length=3)}


def _region() -> dict:
    return {"center": MISSING, "radius": 0.22, "inner_radius": 0.1}


@dataclass
class DeflectedODConf:
    _target_: str = "emds_lab.experiments.exp2.components.deflected_od"
    A: float = 1.0
    attractor: list[float] = MISSING
    alpha_deg: float = 35.0
    region: Any = field(default_factory=_region)  # center (3,), radius, inner_radius (m)
    max_speed: Optional[float] = 0.07
    _checks_: ClassVar[dict[str, Check]] = {"A": POSITIVE, "max_speed": POSITIVE,
                                             "attractor": each(NUMBER, length=3)}


@dataclass
class LateralModulationConf:
    _target_: str = "emds_lab.experiments.exp2.components.lateral_modulation"
    alpha_deg: float = 35.0
    region: Any = field(default_factory=_region)  # center (3,), radius, inner_radius (m)


# --- tasks -------------------------------------------------------------------------------
@dataclass
class ObstacleTaskConf:
    _target_: str = "emds_lab.experiments.exp2.obstacles.AvoidOverTask"
    name: str = "avoid_over"
    duration: float = 30.0
    x0: list[float] = MISSING
    target: list[float] = MISSING
    z_safe: float = 0.9
    reach_tolerance: float = 0.02
    stop_after_reach: Optional[float] = 1.0
    fixed_h: float = 0.0
    signal_dim: int = 1
    # keys of emds_lab.signals.contact.CollisionDetector (its defaults), see _checked_as_
    detector: dict[str, Any] = field(default_factory=dict)
    force_arrow_scale: float = 0.02
    plot: bool = True
    path_every: int = 1
    _checks_: ClassVar[dict[str, Check]] = {
        "duration": POSITIVE, "x0": each(NUMBER, length=3), "target": each(NUMBER, length=3),
        "reach_tolerance": POSITIVE, "stop_after_reach": NONNEG, "fixed_h": UNIT,
        "signal_dim": COUNT, "force_arrow_scale": NONNEG, "path_every": COUNT}
    _checked_as_: ClassVar[dict[str, Any]] = {
        "detector": "emds_lab.signals.contact.CollisionDetector"}


@dataclass
class NavigateAngleTaskConf(ObstacleTaskConf):
    _target_: str = "emds_lab.experiments.exp2.obstacles.NavigateAngleTask"
    name: str = "navigate_angle"
    fixed_h: float = 0.5
    signal_dim: int = 2


@dataclass
class TeacherConf:
    kind: str = "avoid_over"  # avoid_over | navigate_angle
    mode: str = "teacher"  # teacher (slider samples) | demonstrator (eq. 6 from motion)
    params: dict = field(default_factory=dict)


@dataclass
class TeachAvoidOverTaskConf(ObstacleTaskConf):
    _target_: str = "emds_lab.experiments.exp2.obstacles_teach.TeachAvoidOverTask"
    name: str = "teach_avoid_over"
    teacher: TeacherConf = field(default_factory=TeacherConf)
    sample_every: int = 5
    object_poses: Optional[list[list[float]]] = None
    demo_offset: Optional[float] = None
    demo_progress: float = 0.45
    gp: dict = field(default_factory=dict)
    _checked_as_: ClassVar[dict[str, Any]] = {"gp": (
        "emds_lab.learning.activation_learning.fit_activation_from_samples", "prior_mean")}
    _checks_: ClassVar[dict[str, Check]] = {
        "sample_every": COUNT, "demo_progress": UNIT}


@dataclass
class TeachNavigateAngleTaskConf(TeachAvoidOverTaskConf):
    _target_: str = "emds_lab.experiments.exp2.obstacles_teach.TeachNavigateAngleTask"
    name: str = "demo_navigate_angle"
    fixed_h: float = 0.5
    signal_dim: int = 2


for _group, _option, _schema in [
    ("signal", "contact_timer", ContactTimerSignalConf),
    ("signal", "contact_angle", ContactAngleSignalConf),
    ("modulation", "exp2a_over", OverObstacleModulationConf),
    ("od", "exp2b_lateral", DeflectedODConf),
    ("modulation", "exp2b_lateral", LateralModulationConf),
    ("task", "avoid_over", ObstacleTaskConf),
    ("task", "navigate_angle", NavigateAngleTaskConf),
    ("task", "teach_avoid_over", TeachAvoidOverTaskConf),
    ("task", "teach_navigate_angle", TeachNavigateAngleTaskConf),
]:
    register(_group, _option, _schema)
