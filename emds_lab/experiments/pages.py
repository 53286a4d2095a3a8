"""Documentation pages rendered from result files: every figure a page quotes comes from
the JSON or CSV file that holds it.

A template is a Markdown file with fields ``{{ FILE#POINTER | FORMAT }}``:

- ``FILE`` is a path relative to the repository root (``docs/bench/bench_lasa.json``);
- ``POINTER`` is a JSON pointer (RFC 6901, ``/summary/test_rmse_mm``) into a JSON file, or
  ``column=AGG`` over a CSV file's rows, optionally filtered
  (``grasped=mean?object=drill&failure!=``: ``KEY=VALUE`` keeps the rows that hold VALUE,
  ``KEY!=VALUE`` those that do not, so ``KEY!=`` those where KEY is not empty; ``AGG`` is
  one of ``mean``, ``sum``, ``count``, ``min``, ``max``);
- ``FORMAT`` is a Python format spec (``.2f``, ``.1%``, ``,d``), optionally after a factor
  the value is multiplied by first (``*100 .1f``: metres written in centimetres); without it
  the value is written as it is.

:func:`render` fills a template; :func:`render_all` writes each template of
``docs/templates/`` to the page it names in its first line (``<!-- page: README.md -->``),
and ``tests/test_pages.py`` fails when a page differs from its rendering.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path
from typing import Any

FIELD = re.compile(r"\{\{\s*([^}#|]+?)\s*#\s*([^}|]+?)\s*(?:\|\s*([^}]*?)\s*)?\}\}")
PAGE = re.compile(r"^<!-- page: (\S+) -->\n")
AGGREGATES = ("mean", "sum", "count", "min", "max")


class PageError(ValueError):
    """A template names a file, key or format that does not resolve."""


def _pointer(doc: Any, pointer: str, where: str) -> Any:
    node = doc
    for raw in pointer.strip("/").split("/") if pointer.strip("/") else []:
        part = raw.replace("~1", "/").replace("~0", "~")
        if isinstance(node, list):
            try:
                node = node[int(part)]
            except (ValueError, IndexError):
                raise PageError(f"{where}: no item {part!r}") from None
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            raise PageError(f"{where}: no key {part!r}")
    return node


def _number(text: str) -> float | bool | str:
    if text in ("True", "False", "true", "false"):
        return text.lower() == "true"
    try:
        return float(text)
    except ValueError:
        return text


def _csv_value(path: Path, spec: str, where: str) -> Any:
    query, _, filters = spec.partition("?")
    column, _, agg = query.partition("=")
    if agg not in AGGREGATES:
        raise PageError(f"{where}: expected COLUMN=AGG with AGG one of {AGGREGATES}")
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    for cond in filter(None, filters.split("&")):
        key, _, want = cond.partition("=")
        if key.endswith("!"):  # KEY!=VALUE; KEY!= keeps the rows where KEY is not empty
            rows = [r for r in rows if r.get(key[:-1]) != want]
        else:
            rows = [r for r in rows if r.get(key) == want]
    if agg == "count":
        return len(rows)
    if not rows or column not in rows[0]:
        raise PageError(f"{where}: no rows with a column {column!r}")
    values = [_number(r[column]) for r in rows if r[column] != ""]
    nums = [float(v) for v in values if not isinstance(v, str)]
    if not nums:
        raise PageError(f"{where}: column {column!r} holds no numbers")
    return {"mean": sum(nums) / len(nums), "sum": sum(nums), "min": min(nums),
            "max": max(nums)}[agg]


def value(root: Path, file: str, pointer: str) -> Any:
    """The value a field names (see the module docstring)."""
    path = (root / file).resolve()
    where = f"{file}#{pointer}"
    if not path.is_relative_to(root.resolve()) or not path.is_file():
        raise PageError(f"{where}: no such file in the repository")
    if path.suffix == ".csv":
        return _csv_value(path, pointer, where)
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise PageError(f"{where}: not a JSON file ({err})") from None
    return _pointer(doc, pointer, where)


def render(text: str, root: Path) -> str:
    """``text`` with every field replaced by its value, formatted."""

    def fill(m: re.Match) -> str:
        file, pointer, spec = m.group(1), m.group(2), m.group(3) or ""
        v = value(root, file, pointer)
        try:
            if spec.startswith("*"):
                factor, _, spec = spec[1:].partition(" ")
                v = float(factor) * v
            return format(v, spec) if spec else str(v)
        except (TypeError, ValueError):
            raise PageError(f"{file}#{pointer}: cannot format {v!r} as {spec!r}") from None

    return FIELD.sub(fill, text)


def templates(root: Path) -> dict[Path, str]:
    """Each page of ``root/docs/templates/`` and its rendering, by the page's path."""
    out = {}
    for tpl in sorted((root / "docs" / "templates").glob("*.md")):
        text = tpl.read_text()
        m = PAGE.match(text)
        if not m:
            raise PageError(f"{tpl}: expected a first line '<!-- page: PATH -->'")
        out[root / m.group(1)] = render(text[m.end():], root)
    return out


def render_all(root: Path) -> list[Path]:
    """Write every page rendered from its template; returns the pages that changed."""
    changed = []
    for page, text in templates(root).items():
        if not page.is_file() or page.read_text() != text:
            page.write_text(text)
            changed.append(page)
    return changed
