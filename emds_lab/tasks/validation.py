"""The validation of a composed config against the schemas, before anything is built.

:func:`validate` checks the composed config by ``_target_`` (which also covers user YAML
files that do not name a schema and configs read back from a log): keys, types, ranges,
the limits of :mod:`emds_lab.tasks.limits` and the pairings of components.
:func:`check_host` checks what a config needs of the machine that runs it.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import inspect
import os
import typing
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from .checks import FILE_NAME, check_consistency, check_finite, check_pairings, schema_checks
from .errors import ConfigError
from .limits import check_limits
from .schemas import SCHEMAS, Config

_ABSENT = object()

def validate(cfg: DictConfig) -> None:
    """Check a composed config before anything is built.

    The top level against :class:`~emds_lab.tasks.schemas.Config`: no unknown key (also
    none added with ``+``), none deleted (``~log``), every component a ``_target_``. Every
    component node (found by ``_target_``) against its schema: no unknown key, the
    declared types and ranges (``_checks_``); no mandatory value left ``???``; every
    interpolation resolves; every number finite; the values that must agree with each
    other (:func:`emds_lab.tasks.checks.check_consistency`); what each component needs of
    the plant (:func:`emds_lab.tasks.checks.check_pairings`); and the limits of time,
    steps, memory and magnitude (:func:`emds_lab.tasks.limits.check_limits`). The same
    rules check a config read back from a log.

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

    _check_top_level(cfg)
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
    check_pairings(plain, SCHEMAS)
    check_limits(plain, SCHEMAS)
    check_output_names(plain)


def check_output_names(plain: dict) -> None:
    """The names a run turns into files (``task.name``: its figures; ``task.learn.artifact``:
    the learned model) are plain file names, so every output stays in the run's folder."""
    task = plain.get("task") if isinstance(plain.get("task"), dict) else {}
    FILE_NAME("task.name", task.get("name"))
    learn = task.get("learn") if isinstance(task.get("learn"), dict) else {}
    FILE_NAME("task.learn.artifact", learn.get("artifact"))


def check_host(cfg: DictConfig) -> None:
    """Check what a config needs of this machine: a display for ``plant.world.gui``.

    Raises
    ------
    ConfigError
        ``plant.world.gui`` is true and no display is set (``DISPLAY``).
    """
    gui = OmegaConf.select(cfg, "plant.world.gui", default=None)
    if gui is True and not os.environ.get("DISPLAY"):
        raise ConfigError("plant.world.gui", "false on a machine without a display (DISPLAY "
                          "is not set)", gui)


def _check_top_level(cfg: DictConfig) -> None:
    """The top level against :class:`~emds_lab.tasks.schemas.Config` (see :func:`validate`)."""
    fields = _schema_fields(Config)
    for key in cfg.keys():
        if key not in fields and not (key in Config._retired_ and cfg._get_node(key)._is_none()):
            raise ConfigError(f"{key}: expected one of the top-level keys: "
                              f"{', '.join(fields)}; got an unknown key {key!r}")
    for key, kind in fields.items():
        if key not in cfg.keys():  # (``in cfg`` is False for a value left ???)
            raise ConfigError(key, f"a value (the config needs {key}; it was deleted, e.g. "
                              f"with ~{key})")
        node = cfg._get_node(key)
        if node._is_missing() or node._is_interpolation():
            continue  # reported with its key below (mandatory value, interpolation)
        mapping = isinstance(node, DictConfig) and not node._is_none()
        if dataclasses.is_dataclass(kind) and mapping:
            _check_keys(kind, node, key, f"the config ({key})")
        elif key in Config._components_ and not (mapping and "_target_" in node) \
                and not (node._is_none() and Config._components_[key]):
            optional = " or null" if Config._components_[key] else ""
            raise ConfigError(key, f"a component: a mapping with _target_ (an option of "
                              f"conf/{key}/ such as {key}=...){optional}", node)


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
    for key, check in schema_checks(schema).items():  # a dotted key: a value of a sub-mapping
        value: Any = node
        for part in key.split("."):
            value = value[part] if isinstance(value, dict) and part in value else _ABSENT
        if value is not _ABSENT:
            check(f"{path}.{key}" if path else key, value)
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
