"""Typed config schemas (dataclasses) for every component, registered in Hydra's ConfigStore.

Each shipped YAML option extends its schema through its defaults list
(``defaults: [linear_schema, _self_]``), so Hydra rejects a misspelt key or a wrong type
with the key named. :func:`validate` checks the composed config again by ``_target_``,
which also covers user YAML files that do not name a schema and configs read back from a
log. :data:`SCHEMAS` is the list of the project's own components: ``emds-lab-replay
--check`` instantiates nothing else unless asked to.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import inspect
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from .checks import (
    COUNT,
    NONNEG,
    NUMBER,
    POSITIVE,
    UNIT,
    Check,
    check_consistency,
    check_finite,
    each,
    int_ge,
    one_of,
    scalar_or_each,
    schema_checks,
    within,
)
from .errors import ConfigError

#: Small data files shipped with the package (demonstrations, teacher samples).
DATA_DIR = Path(__file__).resolve().parents[1] / "data"


def data_path(name: str) -> str:
    """``${emds_data:NAME}`` in YAML: the path of a file shipped in emds_lab/data/."""
    path = DATA_DIR / name
    if not path.is_file():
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
        "flush_interval_s": Check(lambda v: v > 0, "a number of seconds > 0"),
        "state_every": COUNT, "scene_every": COUNT,
        "live_port": Check(lambda v: 0 <= v <= 65535, "a TCP port in 0..65535 (0: any free)"),
        "live_wait_s": Check(lambda v: v >= 0, "a number of seconds >= 0")}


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
    """Check a composed config before anything is built.

    Every component node (found by ``_target_``) against its schema: no unknown key (also
    none added with ``+``), the declared types and ranges (``_checks_``); no mandatory
    value left ``???``; every interpolation resolves; every number finite; and the values
    that must agree with each other (:func:`emds_lab.tasks.checks.check_consistency`).

    Raises
    ------
    ConfigError
        Naming the full key (e.g. ``od.max_sped``) and what was expected.
    """
    def visit(node: Any, path: str) -> None:
        if not isinstance(node, (DictConfig, ListConfig)) or node._is_none() \
                or node._is_missing() or node._is_interpolation():
            return
        if isinstance(node, DictConfig):
            target = node.get("_target_") if "_target_" in node else None
            schema = SCHEMAS.get(target) if isinstance(target, str) else None
            if schema is not None:
                _check_keys(schema, node, path, target)
                _check_as_dataclasses(schema, node, path)
                try:
                    OmegaConf.merge(_structured(schema), node)
                except OmegaConfBaseException as err:
                    raise _omegaconf_error(err, path) from None
            for key in node.keys():
                visit(node._get_node(key), f"{path}.{key}" if path else str(key))
        elif isinstance(node, ListConfig):
            for i, item in enumerate(node._iter_ex(resolve=False)):
                visit(item, f"{path}[{i}]")

    visit(cfg, "")
    try:
        plain = OmegaConf.to_container(cfg, resolve=True)
    except OmegaConfBaseException as err:
        cause = err
        while cause is not None and not isinstance(cause, ConfigError):
            cause = cause.__cause__ or cause.__context__
        if cause is not None:
            raise cause.at(err.full_key) from None
        raise _omegaconf_error(err, "") from None
    _check_missing(plain, "")
    check_finite(plain)
    _check_values(plain, "")
    _apply_checks(Config, plain, "")  # seed, log.*
    check_consistency(plain)


@functools.lru_cache(maxsize=None)
def _structured(schema: type) -> DictConfig:
    """The typed config of a schema (made once: ``OmegaConf.merge`` copies it)."""
    return OmegaConf.structured(schema)


def _check_missing(node: Any, path: str) -> None:
    """Refuse a mandatory value left ``???``."""
    if isinstance(node, dict):
        for key, value in node.items():
            _check_missing(value, f"{path}.{key}" if path else str(key))
    elif isinstance(node, list):
        for i, item in enumerate(node):
            _check_missing(item, f"{path}[{i}]")
    elif node == "???":
        raise ConfigError(path, f"a value (it is mandatory: set {path}=...)", "???")


def _omegaconf_error(err: OmegaConfBaseException, path: str) -> ConfigError:
    key = getattr(err, "full_key", None) or getattr(err, "key", None)
    where = f"{path}.{key}" if key and path else (key or path)
    reason = " ".join(str(getattr(err, "msg", err)).split()).split(" full_key:")[0]
    return ConfigError(f"{where}: {reason}")


def _schema_fields(schema: type) -> dict[str, Any]:
    """Field name -> type of a schema dataclass (types resolved)."""
    hints = typing.get_type_hints(schema)
    return {f.name: hints.get(f.name, Any) for f in dataclasses.fields(schema)}


def _check_keys(schema: type, node: DictConfig, path: str, target: str) -> None:
    """Refuse a key the schema does not have, also in its nested typed sub-configs."""
    fields = _schema_fields(schema)
    for key in node.keys():
        where = f"{path}.{key}" if path else str(key)
        if key not in fields:
            valid = ", ".join(k for k in fields if k != "_target_")
            raise ConfigError(f"{where}: expected one of the keys of {target}: {valid}; "
                              f"got an unknown key {key!r}")
        sub = node._get_node(key)
        if dataclasses.is_dataclass(fields[key]) and isinstance(sub, DictConfig) \
                and "_target_" not in sub:
            _check_keys(fields[key], sub, where, f"{target} ({key})")


def _check_as_dataclasses(schema: type, node: DictConfig, path: str) -> None:
    """Check the plain-dict fields a schema names in ``_checked_as_``.

    ``_checked_as_`` maps a field to the dotted path of what holds its keys and defaults: a
    dataclass (keys and types checked) or a function (keys checked against its keyword
    parameters); a tuple ``(path, key, ...)`` excludes the keys the caller passes itself.
    """
    checked: dict[str, Any] = {}
    for cls in reversed(schema.__mro__):
        checked.update(cls.__dict__.get("_checked_as_", {}))
    for key, spec in checked.items():
        sub = node._get_node(key) if key in node else None
        if not isinstance(sub, DictConfig) or sub._is_none() or sub._is_interpolation():
            continue
        dotted, *excluded = (spec,) if isinstance(spec, str) else spec
        module, _, name = dotted.rpartition(".")
        kind = getattr(importlib.import_module(module), name)
        where = f"{path}.{key}" if path else key
        if dataclasses.is_dataclass(kind):
            valid = [f.name for f in dataclasses.fields(kind)]
        else:
            valid = [p.name for p in inspect.signature(kind).parameters.values()
                     if p.default is not inspect.Parameter.empty and p.name not in excluded]
        for sub_key in sub.keys():
            if sub_key not in valid:
                raise ConfigError(f"{where}.{sub_key}: expected one of the keys of {dotted}: "
                                  f"{', '.join(valid)}; got an unknown key {sub_key!r}")
        if dataclasses.is_dataclass(kind):
            typed = _structured(kind)
            OmegaConf.set_readonly(typed, False)
            try:
                OmegaConf.merge(typed, sub)
            except OmegaConfBaseException as err:
                raise _omegaconf_error(err, where) from None


def _locate(dotted: str) -> Any:
    """The object a dotted path names: a module, then attributes (``pkg.mod.Class.method``)."""
    parts = dotted.split(".")
    for i in range(len(parts) - 1, 0, -1):
        try:
            found = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            found = getattr(found, attr)
        return found
    raise ImportError(dotted)


def _check_values(node: Any, path: str) -> None:
    """Apply the ``_checks_`` of the schema of every component in a plain config."""
    if isinstance(node, dict):
        schema = SCHEMAS.get(node.get("_target_")) if "_target_" in node else None
        if schema is not None:
            _apply_checks(schema, node, path)
        for key, value in node.items():
            _check_values(value, f"{path}.{key}" if path else str(key))
    elif isinstance(node, list):
        for i, item in enumerate(node):
            _check_values(item, f"{path}[{i}]")


def _apply_checks(schema: type, node: dict, path: str) -> None:
    for key, check in schema_checks(schema).items():
        if key in node:
            check(f"{path}.{key}" if path else key, node[key])
    for key, dotted in schema.__dict__.get("_parsed_as_", {}).items():
        if isinstance(node.get(key), dict):
            try:
                _locate(dotted)(node[key])
            except (TypeError, ValueError) as err:
                where = f"{path}.{key}" if path else key
                owner = dotted.rsplit(".", 2)[-2]
                raise ConfigError(f"{where}: expected {owner} values ({err})") from None
    for key, kind in _schema_fields(schema).items():
        if dataclasses.is_dataclass(kind) and isinstance(node.get(key), dict) \
                and "_target_" not in node[key]:
            _apply_checks(kind, node[key], f"{path}.{key}" if path else key)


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
