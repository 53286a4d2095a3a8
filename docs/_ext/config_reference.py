"""Sphinx extension: the config reference, generated from the schema dataclasses.

At build time every group of the shipped ``conf/`` folder is listed with its options; each
option's keys come from the typed schema it extends (the dataclass registered for its
``_target_``), with the key's type, its default (the option's YAML value, else the
dataclass default) and the range the schema declares (``_checks_``). The page is written to
``reference/config.md`` before the sources are read, so it is never edited by hand.
"""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path
from typing import Any

HEADER = """# Config reference

Generated from the schema dataclasses at build time. Each group is a folder of `conf/`;
choose an option with `group=option` on the command line and set a key with
`group.key=value`. *Default* is the option's value (its YAML file), else the schema's;
*range* is what the config check accepts (`emds-lab: config error: ...` otherwise).

"""


def _type_name(tp: Any) -> str:
    if isinstance(tp, str):
        return tp
    origin = typing.get_origin(tp)
    if origin is typing.Union:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        inner = " | ".join(_type_name(a) for a in args)
        return f"{inner} | None" if len(args) < len(typing.get_args(tp)) else inner
    if origin is not None:
        args = ", ".join(_type_name(a) for a in typing.get_args(tp))
        return f"{getattr(origin, '__name__', str(origin))}[{args}]"
    if tp is Any:
        return "any"
    return getattr(tp, "__name__", str(tp))


def _fmt(value: Any) -> str:
    from omegaconf import MISSING

    if value is MISSING or value == "???":
        return "*(required)*"
    text = repr(value) if not isinstance(value, str) else f"'{value}'"
    text = text.replace("|", "\\|")
    return f"`{text}`" if len(text) < 60 else f"`{text[:57]}...`"


def _rows(schema: type, values: dict, prefix: str = "") -> list[str]:
    from omegaconf import MISSING

    checks = getattr(schema, "_checks_", {}) or {}
    hints = typing.get_type_hints(schema) if dataclasses.is_dataclass(schema) else {}
    rows = []
    for f in dataclasses.fields(schema):
        if f.name.startswith("_"):
            continue
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
            default = f.default_factory()  # type: ignore[misc]
        else:
            default = MISSING
        value = values.get(f.name, default) if isinstance(values, dict) else default
        tp = hints.get(f.name, f.type)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(tp):
            nested = value if isinstance(value, dict) else {}
            rows.extend(_rows(tp, nested, prefix=f"{key}."))
            continue
        if dataclasses.is_dataclass(value):
            value = dataclasses.asdict(value)
        check = checks.get(f.name)
        rng = check.expected if check is not None else ""
        rows.append(f"| `{key}` | {_type_name(tp).replace('|', chr(92) + '|')} | "
                    f"{_fmt(value)} | {rng.replace('|', chr(92) + '|')} |")
    return rows


def _schema_by_name(group: str, name: str) -> type | None:
    """The dataclass behind the ConfigStore entry ``group/name`` (e.g. ``od/linear_schema``)."""
    from hydra.core.config_store import ConfigStore

    from emds_lab.tasks.schemas import SCHEMAS

    node = ConfigStore.instance().repo
    for part in group.split("/"):
        node = node.get(part, {}) if isinstance(node, dict) else {}
    entry = node.get(f"{name}.yaml") if isinstance(node, dict) else None
    target = getattr(getattr(entry, "node", None), "_target_", None)
    return SCHEMAS.get(target) if isinstance(target, str) else None


def _option_schema(raw: dict, defaults: list, group: str) -> type | None:
    """The schema an option extends: by its ``_target_``, else by its ``*_schema`` default."""
    from emds_lab.tasks.schemas import SCHEMAS

    target = raw.get("_target_")
    if isinstance(target, str) and target in SCHEMAS:
        return SCHEMAS[target]
    for entry in defaults:
        if isinstance(entry, str) and entry.split("@")[0].endswith("_schema"):
            ref = entry.split("@")[0].lstrip("/")
            sub, _, name = ref.rpartition("/")
            found = _schema_by_name(sub or group, name)
            if found is not None:
                return found
    return None


def render(conf_dir: Path) -> str:
    """The config reference page (Markdown) for the groups of ``conf_dir``."""
    import yaml

    import emds_lab.experiments  # noqa: F401  (registers the experiments' schemas)

    out = [HEADER]
    for group_dir in sorted(p for p in conf_dir.iterdir() if p.is_dir()):
        group = group_dir.name
        if group == "hydra":
            continue
        out.append(f"## `{group}`\n")
        for path in sorted(group_dir.glob("*.yaml")):
            raw = yaml.safe_load(path.read_text()) or {}
            defaults = raw.get("defaults", []) if isinstance(raw, dict) else []
            body = raw.get(group, raw) if isinstance(raw, dict) and group in raw else raw
            body = {k: v for k, v in body.items() if k != "defaults"} \
                if isinstance(body, dict) else {}
            schema = _option_schema(body, defaults, group)
            if group == "task" or group == "experiment":
                picks = [e for e in defaults if isinstance(e, dict)]
                if picks:
                    chosen = ", ".join(f"`{k.replace('override ', '').lstrip('/')}={v}`"
                                       for e in picks for k, v in e.items())
                    out.append(f"### `{group}={path.stem}`\n")
                    out.append((_first_comment(path) + " " if _first_comment(path) else "")
                               + f"Chooses {chosen}.\n")
                    if schema is not None:
                        out.append("| key | type | default | range |\n|---|---|---|---|")
                        out.extend(_rows(schema, body, prefix=f"{group}."))
                        out.append("")
                    continue
            comment = _first_comment(path)
            out.append(f"### `{group}={path.stem}`\n")
            if comment:
                out.append(comment + "\n")
            if schema is None:
                keys = ", ".join(f"`{k}`" for k in body) or "none"
                out.append(f"Sets {keys}.\n")
                continue
            out.append(f"Schema `{schema.__module__}.{schema.__name__}`"
                       f" (builds `{body.get('_target_', getattr(schema, '_target_', ''))}`).\n")
            out.append("| key | type | default | range |\n|---|---|---|---|")
            out.extend(_rows(schema, body))
            out.append("")
    return "\n".join(out) + "\n"


def _first_comment(path: Path) -> str:
    lines = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        text = line.lstrip("#").strip()
        if text.startswith("@package") or not text:
            continue
        lines.append(text)
    return " ".join(lines)


def _generate(app: Any) -> None:
    from emds_lab.paths import CONF_DIR

    target = Path(app.srcdir) / "reference" / "config.md"
    target.parent.mkdir(parents=True, exist_ok=True)
    text = render(Path(CONF_DIR))
    if not target.is_file() or target.read_text() != text:
        target.write_text(text)


def setup(app: Any) -> dict:
    app.connect("builder-inited", _generate)
    return {"parallel_read_safe": True, "version": "1.0"}
