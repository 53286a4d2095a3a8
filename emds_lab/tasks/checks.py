"""Value checks of a composed config, run before anything is built.

Four kinds, all raising :class:`~emds_lab.tasks.errors.ConfigError` with the full key:

* every number anywhere in the config is finite (:func:`check_finite`);
* the ranges a schema declares next to its fields (``_checks_ = {"duration": POSITIVE}``,
  see :class:`Check`; a dotted key checks a value of a mapping field: ``"world.objects"``);
* the values that must agree with each other (:func:`check_consistency`): ``x0`` and the
  attractor against the original dynamics' dimension, ...;
* what a component reads of the plant against what the plant reports
  (:func:`check_pairings`: a contact signal needs the wrist wrench).

The limits of time, steps, memory and magnitude are in :mod:`emds_lab.tasks.limits`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from numbers import Real
from typing import Any

from .errors import ConfigError


def _is_number(value: Any) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool)


@dataclass(frozen=True)
class Check:
    """A test of one config value and the words for what it expects.

    ``None`` always passes (optional values); use :data:`REQUIRED` to refuse it.
    """

    test: Callable[[Any], bool]
    expected: str

    def __call__(self, key: str, value: Any) -> None:
        if value is None:
            return
        try:
            ok = bool(self.test(value))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ConfigError(key, self.expected, value)


def gt(lo: float) -> Check:
    return Check(lambda v: _is_number(v) and v > lo, f"a number > {lo}")


def ge(lo: float) -> Check:
    return Check(lambda v: _is_number(v) and v >= lo, f"a number >= {lo}")


def int_ge(lo: int) -> Check:
    return Check(lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= lo,
                 f"an integer >= {lo}")


def within(lo: float, hi: float, lo_open: bool = False, hi_open: bool = False) -> Check:
    left, right = "(" if lo_open else "[", ")" if hi_open else "]"

    def test(v: Any) -> bool:
        return (_is_number(v) and (v > lo if lo_open else v >= lo)
                and (v < hi if hi_open else v <= hi))

    return Check(test, f"a number in {left}{lo}, {hi}{right}")


def one_of(*choices: Any) -> Check:
    return Check(lambda v: v in choices, f"one of {list(choices)}")


def each(check: Check, length: int | None = None) -> Check:
    """A list (of ``length`` items, if given) whose every item passes ``check``."""
    sized = f"{length} " if length is not None else ""

    def test(v: Any) -> bool:
        if not isinstance(v, (list, tuple)) or (length is not None and len(v) != length):
            return False
        return all(item is not None and check.test(item) for item in v)

    return Check(test, f"a list of {sized}values, each {check.expected}")


def scalar_or_each(check: Check) -> Check:
    """A number passing ``check``, or a list of such numbers (e.g. a length scale per input)."""
    listed = each(check)
    return Check(lambda v: listed.test(v) if isinstance(v, (list, tuple)) else check.test(v),
                 f"{check.expected}, or a list of such")


NUMBER = Check(_is_number, "a number")
POSITIVE = gt(0)
NONNEG = ge(0)
COUNT = int_ge(1)
UNIT = within(0.0, 1.0)
#: A name that becomes a file in a run's folder: no path, so nothing lands outside it.
FILE_NAME = Check(lambda v: isinstance(v, str) and v not in ("", ".", "..")
                  and all(c.isalnum() or c in "_.-" for c in v),
                  "a file name (letters, digits, '_', '.', '-'), not a path")


def declared(schema: type, name: str) -> dict[str, Any]:
    """A mapping a schema class and its bases declare as ``name`` (the subclass wins)."""
    merged: dict[str, Any] = {}
    for cls in reversed(schema.__mro__):
        merged.update(cls.__dict__.get(name, {}))
    return merged


def schema_checks(schema: type) -> dict[str, Check]:
    """The ``_checks_`` of a schema class and of its bases (the subclass wins)."""
    return declared(schema, "_checks_")


# --- every number finite -------------------------------------------------------------------
def check_finite(node: Any, path: str = "") -> None:
    """Refuse NaN and infinity anywhere in a (resolved, plain) config."""
    if isinstance(node, Mapping):
        for key, value in node.items():
            check_finite(value, f"{path}.{key}" if path else str(key))
    elif isinstance(node, (list, tuple)):
        for i, item in enumerate(node):
            check_finite(item, f"{path}[{i}]")
    elif isinstance(node, float) and not math.isfinite(node):
        raise ConfigError(path, "a finite number", node)


# --- values that must agree ----------------------------------------------------------------
def _get(node: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return None
        node = node[part]
    return node


def _length(key: str, value: Any, n: int, what: str) -> None:
    if value is not None and (not isinstance(value, (list, tuple)) or len(value) != n):
        raise ConfigError(key, f"{n} values ({what})", value)


def od_dimension(cfg: Mapping) -> int | None:
    """The state dimension the ``od`` config fixes (its attractor's length), if it does."""
    attractor = _get(cfg, "od.attractor")
    if isinstance(attractor, (list, tuple)) and attractor:
        return len(attractor)
    return None


def check_consistency(cfg: Mapping) -> None:
    """Cross-key checks of a resolved, plain config (see the module docstring)."""
    d = od_dimension(cfg)
    A = _get(cfg, "od.A")
    if d is not None and isinstance(A, (list, tuple)):
        square = len(A) == d and all(isinstance(r, (list, tuple)) and len(r) == d for r in A)
        if not square:
            raise ConfigError("od.A", f"a number or a {d}x{d} matrix (od.attractor has {d} "
                              "values)", A)
    dim = _get(cfg, "modulation.dim")
    if d is not None and dim is not None and dim != d:
        raise ConfigError("modulation.dim", f"{d} (the dimension of od.attractor)", dim)
    mdim = dim if dim is not None else d
    if mdim is not None:
        _length("modulation.locality.center", _get(cfg, "modulation.locality.center"), mdim,
                "the modulation's dimension")
        _length("modulation.axis", _get(cfg, "modulation.axis"), 3, "a rotation axis in 3-D")
    inner, radius = (_get(cfg, "modulation.locality.inner_radius"),
                     _get(cfg, "modulation.locality.radius"))
    if _is_number(inner) and _is_number(radius) and inner >= radius:
        raise ConfigError("modulation.locality.inner_radius",
                          f"a radius < modulation.locality.radius ({radius})", inner)
    if d is not None:
        for key in ("task.x0", "plant.x0"):
            _length(key, _get(cfg, key), d, f"the dimension of od.attractor, {d}")
    index, input_dim = _get(cfg, "hs_model.index"), _get(cfg, "hs_model.input_dim")
    if _is_number(index) and _is_number(input_dim) and not index < input_dim:
        raise ConfigError("hs_model.index", f"an index < hs_model.input_dim ({input_dim})",
                          index)
    _ordered(cfg, "signal", "t0", "t1")
    _ordered(cfg, "hs_model", "s0", "s1")
    _table(cfg, "signal", "t", "s")
    _table(cfg, "hs_model", "s", "h")


def _ordered(cfg: Mapping, group: str, lo: str, hi: str) -> None:
    a, b = _get(cfg, f"{group}.{lo}"), _get(cfg, f"{group}.{hi}")
    if _is_number(a) and _is_number(b) and not b > a:
        raise ConfigError(f"{group}.{hi}", f"a value > {group}.{lo} ({a})", b)


def _table(cfg: Mapping, group: str, x: str, y: str) -> None:
    """A lookup table: ``x`` strictly increasing, ``y`` as long as ``x``."""
    if not str(_get(cfg, f"{group}._target_")).endswith((".TableActivation", ".TableSignal")):
        return
    xs, ys = _get(cfg, f"{group}.{x}"), _get(cfg, f"{group}.{y}")
    if not isinstance(xs, (list, tuple)) or not isinstance(ys, (list, tuple)):
        return
    if len(xs) < 2 or any(not (_is_number(a) and _is_number(b) and b > a)
                          for a, b in zip(xs, xs[1:])):
        raise ConfigError(f"{group}.{x}", "at least 2 strictly increasing numbers", xs)
    if len(ys) != len(xs):
        raise ConfigError(f"{group}.{y}", f"{len(xs)} values (as many as {group}.{x})", ys)


# --- what a component needs of the plant -------------------------------------------------
def check_pairings(cfg: Mapping, schemas: Mapping[str, type]) -> None:
    """Refuse a component that reads what the plant does not report.

    A component's schema lists what it reads from the plant's observations in ``_needs_``
    (``{"wrench": "wrist force-torque reading"}``); a plant's schema lists what it
    reports in ``_reports_``, each with the key of the plant's config that turns it off
    (None: always reported). A plant without a registered schema is not judged.
    """
    plant = cfg.get("plant")
    plant_schema = schemas.get(plant.get("_target_")) if isinstance(plant, Mapping) else None
    if plant_schema is None:
        return
    reports = declared(plant_schema, "_reports_")
    for key, node in cfg.items():
        schema = schemas.get(node.get("_target_")) if isinstance(node, Mapping) else None
        if key == "plant" or schema is None:
            continue
        for need, what in declared(schema, "_needs_").items():
            if need not in reports:
                providers = [t for t, s in schemas.items() if need in declared(s, "_reports_")]
                raise ConfigError(key, f"a {key} that plant {plant['_target_']} can serve: "
                                  f"it reports no {what} (plants that do: "
                                  f"{', '.join(providers)})", node["_target_"])
            switch = reports[need]
            if switch is not None and _get(plant, switch) is False:
                raise ConfigError(f"plant.{switch}", f"true: {key} ({node['_target_']}) reads "
                                  f"the {what}", False)
