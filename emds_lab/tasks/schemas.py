"""Typed config schemas (dataclasses) for every component, registered in Hydra's ConfigStore.

Each shipped YAML option extends its schema through its defaults list
(``defaults: [linear_schema, _self_]``), so Hydra rejects a misspelt key or a wrong type
with the key named. :func:`validate` checks the composed config again by ``_target_``,
which also covers user YAML files that do not name a schema and configs read back from a
log. :data:`SCHEMAS` is the list of the project's own components: ``emds-lab-replay
--check`` instantiates nothing else unless asked to.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException


class ConfigError(ValueError):
    """A config value or key is wrong; the message names the key and what was expected."""


#: Small data files shipped with the package (demonstrations, teacher samples).
DATA_DIR = Path(__file__).resolve().parents[1] / "data"


def data_path(name: str) -> str:
    """``${emds_data:NAME}`` in YAML: the path of a file shipped in emds_lab/data/."""
    path = DATA_DIR / name
    if not path.is_file():
        shipped = sorted(p.name for p in DATA_DIR.glob("*")) if DATA_DIR.is_dir() else []
        raise ConfigError(f"${{emds_data:{name}}}: no such file in {DATA_DIR}; shipped: {shipped}")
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


# --- modulation --------------------------------------------------------------------------
@dataclass
class LocalityConf:
    kind: str = "bump"  # bump | gaussian | none
    center: Optional[list[float]] = None  # default: the origin of the map's frame
    radius: float = 1.0
    inner_radius: float = 0.0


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


@dataclass
class IdentityModulationConf:
    _target_: str = "emds_lab.tasks.components.identity_modulation"
    dim: int = 2


# --- activation h_s ----------------------------------------------------------------------
@dataclass
class ConstantHsConf:
    _target_: str = "emds_lab.ds.activation.ConstantActivation"
    value: float = 1.0
    input_dim: int = 1


@dataclass
class SmoothStepHsConf:
    _target_: str = "emds_lab.ds.activation.SmoothStepActivation"
    s0: float = 0.0
    s1: float = 1.0
    h0: float = 1.0
    h1: float = 0.0
    index: int = 0
    input_dim: int = 1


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


@dataclass
class PyBulletPlantConf:
    _target_: str = "emds_lab.sim.plant.PyBulletPlant.from_config"
    world: Any = None  # emds_lab.sim.world.WorldConfig keys (checked there, by name)
    plant: Any = None  # emds_lab.sim.plant.PlantConfig keys (checked there, by name)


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


@dataclass
class LearnTaskConf:
    _target_: str = "emds_lab.tasks.learn.LearnTask"
    name: str = "learn"
    kind: str = "od"  # od | gpmds | hs
    learn: Any = None  # keys of emds_lab.learning.{OD,GPMDS,Hs}LearnConfig (checked there)
    duration: float = 1.0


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


@dataclass
class GPMDSModulationConf:
    _target_: str = "emds_lab.learning.load_gpmds_modulation"
    path: str = MISSING
    identity_radius: float = 0.0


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
    teacher: Any = None
    log: LogConf = field(default_factory=LogConf)
    sweep: SweepConf = field(default_factory=SweepConf)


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


def validate(cfg: DictConfig) -> None:
    """Check every component node of a composed config against its schema.

    Raises
    ------
    ConfigError
        Naming the full key (e.g. ``od.max_sped``) and what was expected.
    """
    def visit(node: Any, path: str) -> None:
        if isinstance(node, DictConfig):
            target = node.get("_target_") if "_target_" in node else None
            schema = SCHEMAS.get(target) if isinstance(target, str) else None
            if schema is not None:
                try:
                    OmegaConf.merge(OmegaConf.structured(schema), node)
                except OmegaConfBaseException as err:
                    key = getattr(err, "full_key", None) or getattr(err, "key", None)
                    where = f"{path}.{key}" if key and path else (key or path)
                    reason = str(getattr(err, "msg", err)).splitlines()[0]
                    raise ConfigError(
                        f"config key '{where}': {reason} "
                        f"(component {target}; valid keys: "
                        f"{', '.join(k for k in schema.__dataclass_fields__ if k != '_target_')})"
                    ) from None
            for key in node.keys():
                visit(node.get(key), f"{path}.{key}" if path else str(key))
        elif isinstance(node, ListConfig):
            for i, item in enumerate(node):
                visit(item, f"{path}[{i}]")

    visit(cfg, "")


def targets(cfg: DictConfig) -> list[tuple[str, str]]:
    """Every ``(key, _target_)`` in a config."""
    found: list[tuple[str, str]] = []

    def visit(node: Any, path: str) -> None:
        if isinstance(node, DictConfig):
            if "_target_" in node:
                found.append((path, str(node.get("_target_"))))
            for key in node.keys():
                visit(node.get(key), f"{path}.{key}" if path else str(key))
        elif isinstance(node, ListConfig):
            for i, item in enumerate(node):
                visit(item, f"{path}[{i}]")

    visit(cfg, "")
    return found


def check_targets(cfg: DictConfig, allow_any_target: bool = False) -> None:
    """Refuse a config (e.g. read from a log) that names anything but the project's own
    components, unless ``allow_any_target``: a log is data and must not run arbitrary code."""
    if allow_any_target:
        return
    unknown = [(k, t) for k, t in targets(cfg) if t not in SCHEMAS]
    if unknown:
        listed = ", ".join(f"{k}: {t}" for k, t in unknown)
        raise ConfigError(
            f"the config names components that are not emds_lab's own ({listed}); "
            "pass --allow-any-target to instantiate them anyway"
        )


register_all()
