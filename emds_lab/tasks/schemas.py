"""Typed config schemas (dataclasses) for every component, registered in Hydra's ConfigStore.

Each shipped YAML option extends its schema through its defaults list
(``defaults: [linear_schema, _self_]``), so Hydra rejects a misspelt key or a wrong type
with the key named. A schema declares its value ranges next to its fields (``_checks_``,
see :mod:`emds_lab.tasks.checks`); :func:`emds_lab.tasks.validation.validate` applies
them. :data:`SCHEMAS` is the list of the project's own components, by ``_target_``:
``emds-lab-replay --check`` instantiates nothing else unless asked to.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, OmegaConf

from .checks import (
    COUNT,
    NONNEG,
    NUMBER,
    POSITIVE,
    UNIT,
    Check,
    each,
    int_ge,
    one_of,
    scalar_or_each,
    within,
)
from .errors import ConfigError
from .limits import MAX_DURATION_S

#: Small data files shipped with the package (demonstrations, teacher samples).
DATA_DIR = Path(__file__).resolve().parents[1] / "data"


def data_path(name: str) -> str:
    """``${emds_data:NAME}`` in YAML: the path of a file shipped in emds_lab/data/."""
    path = (DATA_DIR / name).resolve()
    if not path.is_relative_to(DATA_DIR.resolve()) or not path.is_file():
        shipped = sorted(p.name for p in DATA_DIR.glob("*")) if DATA_DIR.is_dir() else []
        raise ConfigError(f"${{emds_data:{name}}}", f"a file shipped in {DATA_DIR} "
                          f"({', '.join(shipped)})", f"${{emds_data:{name}}}")
    return str(path)


if not OmegaConf.has_resolver("emds_data"):
    OmegaConf.register_new_resolver("emds_data", data_path)


# --- original dynamics -------------------------------------------------------------------
@dataclass
class LinearODConf:
    _target_: str = "emds_lab.tasks.components.linear_od"
    A: Any = MISSING  # scalar (A * I) or a (d, d) list of lists
    attractor: list[float] = MISSING
    max_speed: Optional[float] = None
    _checks_: ClassVar[dict[str, Check]] = {"max_speed": POSITIVE}


# --- modulation --------------------------------------------------------------------------
@dataclass
class LocalityConf:
    kind: str = "bump"  # bump | gaussian | none
    center: Optional[list[float]] = None  # default: the origin of the map's frame
    radius: float = 1.0
    inner_radius: float = 0.0
    _checks_: ClassVar[dict[str, Check]] = {"kind": one_of("bump", "gaussian", "none"),
                                             "radius": POSITIVE, "inner_radius": NONNEG}


@dataclass
class ProgrammedModulationConf:
    _target_: str = "emds_lab.tasks.components.programmed_modulation"
    dim: int = 2
    phi_c_deg: float = 0.0
    speed_factor: float = 1.0
    axis: Optional[list[float]] = None
    locality: LocalityConf = field(default_factory=LocalityConf)
    kappa_min: float = -0.9
    kappa_max: float = 10.0
    identity_radius: float = 0.0
    relative_to_attractor: bool = False
    _checks_: ClassVar[dict[str, Check]] = {
        "dim": COUNT, "phi_c_deg": within(-180.0, 180.0), "speed_factor": POSITIVE,
        "kappa_min": within(-1.0, 0.0, lo_open=True),
        "kappa_max": NONNEG, "identity_radius": NONNEG}


@dataclass
class IdentityModulationConf:
    _target_: str = "emds_lab.tasks.components.identity_modulation"
    dim: int = 2
    _checks_: ClassVar[dict[str, Check]] = {"dim": COUNT}


# --- activation h_s ----------------------------------------------------------------------
@dataclass
class ConstantHsConf:
    _target_: str = "emds_lab.ds.activation.ConstantActivation"
    value: float = 1.0
    input_dim: int = 1
    _checks_: ClassVar[dict[str, Check]] = {"value": UNIT, "input_dim": COUNT}


@dataclass
class SmoothStepHsConf:
    _target_: str = "emds_lab.ds.activation.SmoothStepActivation"
    s0: float = 0.0
    s1: float = 1.0
    h0: float = 1.0
    h1: float = 0.0
    index: int = 0
    input_dim: int = 1
    _checks_: ClassVar[dict[str, Check]] = {"h0": UNIT, "h1": UNIT, "index": int_ge(0),
                                            "input_dim": COUNT}


@dataclass
class LogisticHsConf(SmoothStepHsConf):
    _target_: str = "emds_lab.ds.activation.LogisticActivation"


@dataclass
class TableHsConf:
    _target_: str = "emds_lab.ds.activation.TableActivation"
    s: list[float] = MISSING
    h: list[float] = MISSING
    index: int = 0
    input_dim: int = 1
    _checks_: ClassVar[dict[str, Check]] = {"h": each(UNIT), "index": int_ge(0),
                                            "input_dim": COUNT}


@dataclass
class GPHsConf:
    _target_: str = "emds_lab.tasks.components.gp_activation"
    samples: Optional[str] = None
    s: Optional[Any] = None
    h: Optional[list[float]] = None
    length_scale: Any = 0.1
    signal_std: float = 1.0
    noise_std: float = 0.05
    prior_mean: float = 0.0
    optimize: bool = False
    max_samples: Optional[int] = None
    _checks_: ClassVar[dict[str, Check]] = {
        "length_scale": scalar_or_each(POSITIVE), "signal_std": POSITIVE, "noise_std": POSITIVE,
        "prior_mean": UNIT,
        "max_samples": int_ge(2)}


# --- s-sources ---------------------------------------------------------------------------
@dataclass
class ConstantSignalConf:
    _target_: str = "emds_lab.signals.profiles.ConstantSignal"
    value: float = 0.0


@dataclass
class StepSignalConf:
    _target_: str = "emds_lab.signals.profiles.StepSignal"
    t_step: float = 1.0
    low: float = 0.0
    high: float = 1.0


@dataclass
class RampSignalConf:
    _target_: str = "emds_lab.signals.profiles.RampSignal"
    t0: float = 0.0
    t1: float = 1.0
    low: float = 0.0
    high: float = 1.0


@dataclass
class SmoothStepSignalConf(RampSignalConf):
    _target_: str = "emds_lab.signals.profiles.SmoothStepSignal"


@dataclass
class TableSignalConf:
    _target_: str = "emds_lab.signals.profiles.TableSignal"
    t: list[float] = MISSING
    s: list[float] = MISSING


# --- plants and tasks --------------------------------------------------------------------
@dataclass
class KinematicPlantConf:
    _target_: str = "emds_lab.tasks.kinematic.KinematicPlant"
    dt: float = 0.005
    x0: Optional[list[float]] = None
    method: str = "rk4"
    _checks_: ClassVar[dict[str, Check]] = {"dt": POSITIVE, "method": one_of("rk4", "euler")}
    # what its observations hold besides the state (emds_lab.tasks.checks.check_pairings)
    _reports_: ClassVar[dict[str, Optional[str]]] = {}
    # memory of a recorded step (emds_lab.tasks.limits; tests/tasks/test_config_values.py
    # checks it against a run)
    _step_bytes_: ClassVar[int] = 1536


@dataclass
class PyBulletPlantConf:
    _target_: str = "emds_lab.sim.plant.PyBulletPlant.from_config"
    world: Any = None  # emds_lab.sim.world.WorldConfig keys
    plant: Any = None  # emds_lab.sim.plant.PlantConfig keys
    # parsed (names, values) by the classes that hold them, in validate, before any build
    _parsed_as_: ClassVar[dict[str, str]] = {
        "world": "emds_lab.sim.world.WorldConfig.from_dict",
        "plant": "emds_lab.sim.plant.PlantConfig.from_dict",
    }
    _checks_: ClassVar[dict[str, Check]] = {
        "world.objects": Check(lambda v: isinstance(v, list) and len(v) > 0,
                               "a list of at least one object (emds_lab.sim.world.ObjectConfig "
                               "keys)")}
    # what it reports, each with the key that turns it off (check_pairings)
    _reports_: ClassVar[dict[str, Optional[str]]] = {"wrench": "plant.read_wrench",
                                                     "contacts": None}
    _step_bytes_: ClassVar[int] = 4096  # a step's tactile contacts and extras too


@dataclass
class RolloutTaskConf:
    _target_: str = "emds_lab.tasks.rollout.RolloutTask"
    name: str = "rollout"
    duration: float = 5.0
    x0: list[float] = MISSING
    tolerance: float = 1e-3
    limit_cycle_window: float = 2.0
    plot: bool = True
    plot_extent: Optional[list[float]] = None  # [xmin, xmax, ymin, ymax]
    _checks_: ClassVar[dict[str, Check]] = {
        "duration": POSITIVE, "tolerance": POSITIVE, "limit_cycle_window": POSITIVE,
        "plot_extent": each(NUMBER, length=4)}


@dataclass
class LearnTaskConf:
    _target_: str = "emds_lab.tasks.learn.LearnTask"
    name: str = "learn"
    kind: str = "od"  # od | gpmds | hs
    learn: Any = None  # keys of emds_lab.learning.{OD,GPMDS,Hs}LearnConfig (checked there)
    duration: float = 1.0
    _checks_: ClassVar[dict[str, Check]] = {"kind": one_of("od", "gpmds", "hs"),
                                            "duration": POSITIVE}


# --- learned components (artifacts written by the learn_* tasks) ---------------------------
@dataclass
class LearnedODConf:
    _target_: str = "emds_lab.learning.load_od"
    path: str = MISSING


@dataclass
class FitODConf:
    _target_: str = "emds_lab.learning.fit_od"
    demos: str = MISSING
    method: str = "seds"
    attractor: Optional[list[float]] = None
    n_components: Optional[int] = None
    max_components: int = 6
    seed: int = 0
    _checks_: ClassVar[dict[str, Check]] = {"n_components": COUNT, "max_components": COUNT,
                                             "seed": int_ge(0)}


@dataclass
class GPMDSModulationConf:
    _target_: str = "emds_lab.learning.load_gpmds_modulation"
    path: str = MISSING
    identity_radius: Optional[float] = None  # None: the artifact's data-sized identity ball
    _checks_: ClassVar[dict[str, Check]] = {"identity_radius": NONNEG}


@dataclass
class LearnedHsConf:
    _target_: str = "emds_lab.learning.load_activation"
    path: str = MISSING


@dataclass
class LogConf:
    enabled: bool = True
    flush_interval_s: float = 1.0
    state_every: int = 1  # log the loop state every N steps
    scene_every: int = 20  # log frames and scene every N steps
    live: bool = False  # also serve the run to Foxglove on a WebSocket (Foxglove SDK)
    live_host: str = "127.0.0.1"
    live_port: int = 8765  # 0: any free port (the run logs which)
    live_wait_s: float = 0.0  # after the first step, wait up to this long for Foxglove
    _checks_: ClassVar[dict[str, Check]] = {
        "flush_interval_s": Check(lambda v: 0 < v <= MAX_DURATION_S,
                                  f"a number of seconds > 0 and <= {MAX_DURATION_S:g}"),
        "state_every": COUNT, "scene_every": COUNT,
        "live_port": Check(lambda v: 0 <= v <= 65535, "a TCP port in 0..65535 (0: any free)"),
        "live_wait_s": Check(lambda v: 0 <= v <= MAX_DURATION_S,
                             f"a number of seconds >= 0 and <= {MAX_DURATION_S:g}")}


@dataclass
class SweepConf:
    rerun: bool = False  # -m: rerun trials whose run dir is already complete


@dataclass
class Config:
    seed: int = 0
    task: Any = MISSING
    od: Any = MISSING
    modulation: Any = MISSING
    signal: Any = MISSING
    hs_model: Any = MISSING
    plant: Any = MISSING
    estimator: Any = None
    object: Any = None  # the object of the robot tasks (emds_lab.sim.world.ObjectConfig keys)
    log: LogConf = field(default_factory=LogConf)
    sweep: SweepConf = field(default_factory=SweepConf)
    _checks_: ClassVar[dict[str, Check]] = {"seed": int_ge(0)}
    # the keys that name a component (a mapping with _target_), and whether it may be null
    _components_: ClassVar[dict[str, bool]] = {
        "task": False, "od": False, "modulation": False, "signal": False, "hs_model": False,
        "plant": False, "estimator": True}
    # keys that no config uses but older logs hold (null): accepted so that those logs replay
    _retired_: ClassVar[tuple[str, ...]] = ("teacher",)


# (group, option name, schema): the shipped YAML ``conf/<group>/<option>.yaml`` extends
# ``<option>_schema``.
GROUP_SCHEMAS: list[tuple[str, str, type]] = [
    ("od", "linear", LinearODConf),
    ("modulation", "programmed", ProgrammedModulationConf),
    ("modulation", "none", IdentityModulationConf),
    ("hs_model", "constant", ConstantHsConf),
    ("hs_model", "smoothstep", SmoothStepHsConf),
    ("hs_model", "logistic", LogisticHsConf),
    ("hs_model", "table", TableHsConf),
    ("hs_model", "gp", GPHsConf),
    ("signal", "constant", ConstantSignalConf),
    ("signal", "step", StepSignalConf),
    ("signal", "ramp", RampSignalConf),
    ("signal", "smooth_step", SmoothStepSignalConf),
    ("signal", "table", TableSignalConf),
    ("plant", "kinematic", KinematicPlantConf),
    ("plant", "pybullet", PyBulletPlantConf),
    ("task", "rollout", RolloutTaskConf),
    ("task", "learn", LearnTaskConf),
    ("od", "learned", LearnedODConf),
    ("od", "fit", FitODConf),
    ("modulation", "gp_mds", GPMDSModulationConf),
    ("hs_model", "learned", LearnedHsConf),
]

SCHEMAS: dict[str, type] = {}


def register(group: str, option: str, schema: type) -> None:
    """Register a component schema: in the ConfigStore and in :data:`SCHEMAS` by target."""
    ConfigStore.instance().store(group=group, name=f"{option}_schema", node=schema)
    SCHEMAS[schema._target_] = schema


def register_all() -> None:
    ConfigStore.instance().store(name="base_config", node=Config)
    for group, option, schema in GROUP_SCHEMAS:
        register(group, option, schema)


register_all()
