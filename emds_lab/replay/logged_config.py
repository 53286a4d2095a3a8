"""The config stored in a run log, read as data: what ``emds-lab-replay`` may run from it.

A log can come from anyone, so its ``config`` record is parsed under limits and nothing in
it is evaluated except a short allow-list:

- YAML: a safe loader (OmegaConf's own number rules) that refuses aliases and anchors,
  explicit tags (``!!python/...``, ``!!binary``...), more than :data:`MAX_DEPTH` levels or
  :data:`MAX_NODES` nodes, and texts over :data:`MAX_YAML_BYTES`.
- Interpolations: only plain references to other keys of the same config (``${a.b}``,
  ``${.x}``) and ``${emds_data:NAME}`` (a file shipped in ``emds_lab/data``) are resolved,
  here and not by OmegaConf, with at most :data:`MAX_RESOLVED_NODES` nodes produced. Every
  other resolver (``oc.env``, ``oc.decode``, ``oc.create``, custom ones) is refused.
- Targets: after resolution, every ``_target_`` anywhere (mappings, lists) must name one
  of the project's registered components (:data:`emds_lab.tasks.schemas.SCHEMAS`), unless
  the caller allows any target; a string that mentions ``_target_`` is refused (nothing
  here decodes strings into configs).

The result is a :class:`DictConfig` built from plain values with no interpolation left;
paths to another checkout's shipped data files are pointed at this checkout's
(:func:`relocate_package_data`).
"""

from __future__ import annotations

import os
import re
from typing import Any

import yaml
from omegaconf import DictConfig, OmegaConf
from omegaconf._utils import get_yaml_loader

from emds_lab.tasks.errors import ConfigError
from emds_lab.tasks.schemas import DATA_DIR, SCHEMAS, data_path

MAX_YAML_BYTES = 1 << 20
MAX_DEPTH = 32
MAX_NODES = 100_000
MAX_RESOLVED_NODES = 200_000
MAX_REFERENCE_CHAIN = 16

_INTERPOLATION = re.compile(r"\$\{([^${}]*)\}")
_REFERENCE = re.compile(r"^(\.*)([A-Za-z0-9_\-]+(?:\.[A-Za-z0-9_\-]+)*)$")
_EMDS_DATA = re.compile(r"^emds_data:([A-Za-z0-9_\-][A-Za-z0-9_.\-]*)$")
_PLAIN = (str, int, float, bool, type(None))


class LogConfigError(ConfigError):
    """The config of a log is refused (unsafe or malformed); the message says why."""


class _LogLoader(get_yaml_loader()):  # type: ignore[misc]
    """OmegaConf's safe loader without aliases, anchors, tags, or unbounded nesting."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0
        self._nodes = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.peek_event()
        where = f"line {event.start_mark.line + 1}"
        if isinstance(event, yaml.AliasEvent):
            raise LogConfigError(f"YAML alias *{event.anchor} at {where}: a logged config is "
                                 "plain data and emds-lab never writes aliases")
        if getattr(event, "anchor", None):
            raise LogConfigError(f"YAML anchor &{event.anchor} at {where}: a logged config "
                                 "is plain data and emds-lab never writes anchors")
        if getattr(event, "tag", None) is not None and event.tag != "!":
            raise LogConfigError(f"YAML tag {event.tag} at {where}: a logged config is plain "
                                 "data; tags are refused")
        self._nodes += 1
        if self._nodes > MAX_NODES:
            raise LogConfigError(f"the config has more than {MAX_NODES} YAML nodes")
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise LogConfigError(f"the config nests deeper than {MAX_DEPTH} levels "
                                     f"(at {where})")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def load_yaml(text: str) -> dict[str, Any]:
    """Parse a logged config as plain data (see the module docstring for the limits)."""
    if not isinstance(text, str):
        raise LogConfigError("the config record is not text")
    if len(text.encode("utf-8", "surrogatepass")) > MAX_YAML_BYTES:
        raise LogConfigError(f"the config is {len(text)} characters, more than the "
                             f"{MAX_YAML_BYTES} bytes a logged config may have")
    loader = _LogLoader(text)
    try:
        data = loader.get_single_data()
    except LogConfigError:
        raise
    except yaml.YAMLError as exc:
        reason = " ".join(str(exc).split())
        raise LogConfigError(f"the config is not valid YAML: {reason[:300]}") from None
    except RecursionError:
        raise LogConfigError("the config nests too deeply") from None
    finally:
        loader.dispose()
    if not isinstance(data, dict):
        raise LogConfigError(f"the config is a YAML {type(data).__name__}, expected a mapping")
    return data


class _Resolver:
    """Resolves the allowed interpolations of a plain config, within a node budget."""

    def __init__(self, root: dict[str, Any]) -> None:
        self.root = root
        self.produced = 0
        self.active: list[tuple[str, ...]] = []

    def value(self, node: Any, path: tuple[str, ...]) -> Any:
        self.produced += 1
        if self.produced > MAX_RESOLVED_NODES:
            raise LogConfigError(f"resolving the config's interpolations makes more than "
                                 f"{MAX_RESOLVED_NODES} nodes (an interpolation bomb?)")
        if isinstance(node, dict):
            out = {}
            for key, item in node.items():
                if not isinstance(key, str):
                    raise LogConfigError(f"config key {_name(path)}: key {key!r} is a "
                                         f"{type(key).__name__}, expected a string")
                if "${" in key:
                    raise LogConfigError(f"config key {_name((*path, key))}: interpolations "
                                         "in keys are refused")
                out[key] = self.value(item, (*path, key))
            return out
        if isinstance(node, list):
            return [self.value(item, (*path, str(i))) for i, item in enumerate(node)]
        if isinstance(node, str):
            return self.string(node, path)
        if not isinstance(node, _PLAIN):
            raise LogConfigError(f"config key {_name(path)}: a {type(node).__name__} value; "
                                 "expected plain YAML data")
        return node

    def string(self, text: str, path: tuple[str, ...]) -> Any:
        if "${" not in text:
            return text
        if "\\${" in text:
            raise LogConfigError(f"config key {_name(path)}: escaped interpolation in "
                                 f"{text[:80]!r} is refused")
        whole = _INTERPOLATION.fullmatch(text)
        if whole:
            return self.expression(whole.group(1), path)
        pieces, last = [], 0
        for match in _INTERPOLATION.finditer(text):
            value = self.expression(match.group(1), path)
            if isinstance(value, (dict, list)):
                raise LogConfigError(f"config key {_name(path)}: ${{{match.group(1)}}} is a "
                                     "mapping or list inside a string")
            pieces += [text[last:match.start()], str(value)]
            last = match.end()
        out = "".join(pieces) + text[last:]
        if "${" in text[last:] or any("${" in p for p in pieces[::2]):
            raise LogConfigError(f"config key {_name(path)}: {text[:80]!r} has an "
                                 "interpolation that is not allowed")
        return out

    def expression(self, inner: str, path: tuple[str, ...]) -> Any:
        data = _EMDS_DATA.fullmatch(inner)
        if data:
            return data_path(data.group(1))
        ref = _REFERENCE.fullmatch(inner)
        if ref is None:
            head = inner.split(":", 1)[0].strip() if ":" in inner else inner
            raise LogConfigError(
                f"config key {_name(path)}: ${{{inner[:80]}}} is refused; a log may use only "
                f"${{a.b}} references and ${{emds_data:NAME}}"
                + (f" (resolver {head!r} is not allowed)" if ":" in inner else ""))
        dots, keys = len(ref.group(1)), tuple(ref.group(2).split("."))
        target = (*path[:len(path) - dots], *keys) if dots else keys
        if target in self.active or len(self.active) >= MAX_REFERENCE_CHAIN:
            raise LogConfigError(f"config key {_name(path)}: ${{{inner}}} refers to itself "
                                 "or forms too long a chain")
        node = self.lookup(target, inner, path)
        self.active.append(target)
        try:
            return self.value(node, target)
        finally:
            self.active.pop()

    def lookup(self, keys: tuple[str, ...], inner: str, path: tuple[str, ...]) -> Any:
        node: Any = self.root
        for key in keys:
            if isinstance(node, dict) and key in node:
                node = node[key]
            elif isinstance(node, list) and key.isdigit() and int(key) < len(node):
                node = node[int(key)]
            else:
                raise LogConfigError(f"config key {_name(path)}: ${{{inner}}} names no key "
                                     "of the config")
        return node


def _name(path: tuple[str, ...]) -> str:
    return "'" + ".".join(path) + "'" if path else "(top level)"


def relocate_package_data(data: Any) -> Any:
    """Point, in place, paths into another checkout's ``emds_lab/data`` at this one's.

    A logged config holds ``${emds_data:NAME}`` resolved on the machine that wrote it (an
    absolute path there). A string that is such a path, does not exist here, and names a
    file shipped here is replaced by the local file; nothing else is touched.
    """
    def fix(value: Any) -> Any:
        if isinstance(value, str) and "/emds_lab/data/" in value and value.startswith("/"):
            name = value.rsplit("/", 1)[-1]
            local = DATA_DIR / name
            if value.split("/")[-3:-1] == ["emds_lab", "data"] and local.is_file() \
                    and not os.path.exists(value):
                return str(local)
        return relocate_package_data(value) if isinstance(value, (dict, list)) else value

    if isinstance(data, dict):
        for key, value in data.items():
            data[key] = fix(value)
    elif isinstance(data, list):
        for i, value in enumerate(data):
            data[i] = fix(value)
    return data


def targets_of(data: Any, path: tuple[str, ...] = ()) -> list[tuple[str, str]]:
    """Every ``(key, _target_)`` of resolved plain data; refuses strings naming ``_target_``
    and anything left that looks like an interpolation."""
    found: list[tuple[str, str]] = []
    if isinstance(data, dict):
        if "_target_" in data:
            target = data["_target_"]
            if not isinstance(target, str):
                raise LogConfigError(f"config key {_name((*path, '_target_'))}: a "
                                     f"{type(target).__name__}, expected a dotted name")
            found.append((".".join(path) or "(top level)", target))
        for key, item in data.items():
            found += targets_of(item, (*path, key))
    elif isinstance(data, list):
        for i, item in enumerate(data):
            found += targets_of(item, (*path, str(i)))
    elif isinstance(data, str) and ("_target_" in data or "${" in data):
        raise LogConfigError(f"config key {_name(path)}: the string {data[:80]!r} holds "
                             "'_target_' or '${'; a log's strings are never decoded")
    return found


def config_from_text(text: str, allow_any_target: bool = False
                     ) -> tuple[DictConfig, list[tuple[str, str]]]:
    """The config of a log as a DictConfig with nothing left to resolve.

    Returns
    -------
    cfg : DictConfig
    foreign : list of (key, target)
        Targets that are not emds_lab's own components (empty unless allowed).

    Raises
    ------
    LogConfigError
        Naming what was refused and why.
    """
    plain = load_yaml(text)
    try:
        resolved = _Resolver(plain).value(plain, ())
    except RecursionError:
        raise LogConfigError("the config's interpolations nest too deeply") from None
    found = targets_of(relocate_package_data(resolved))
    foreign = [(key, target) for key, target in found if target not in SCHEMAS]
    if foreign and not allow_any_target:
        listed = ", ".join(f"{k}: {t}" for k, t in foreign)
        raise LogConfigError(f"the config names components that are not emds_lab's own "
                             f"({listed}); pass --allow-any-target to instantiate them anyway")
    return OmegaConf.create(resolved), foreign


__all__ = ["LogConfigError", "config_from_text", "load_yaml", "targets_of"]
