"""Task-specific report presets: which metrics, which contrast, and reference values.

A preset is a small YAML file (every key optional)::

    title: "Experiment 1: search and grasp"
    metrics: [success, time_to_grasp, path_length]   # default: every metric
    contrast: condition                              # key the tests compare across
    reference:                                       # e.g. the paper's numbers
      label: paper
      values:
        - {match: {object: cylinder, condition: emds}, metric: success, value: 0.96}
        - {match: {condition: lmds}, metric: success, value: 0.5}

A reference value applies to every group whose overrides contain all of ``match``; the
first matching entry wins. ``emds-lab-report`` takes a preset by path (``--preset FILE``)
or by name: a preset registered with :func:`register_preset`, else the file
``conf/report/<name>.yaml`` of the shipped configs (e.g. ``--preset exp1_paper``). Without
``--preset`` the report uses the preset named like the runs' task (``task.name``), if one
exists. ``--reference FILE`` takes a file with only ``label`` and ``values`` or a full
preset (whose title, metrics and contrast then apply too, unless ``--preset`` is given).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from emds_lab.paths import CONF_DIR

#: Shipped presets: conf/report/, beside the Hydra config groups (:mod:`emds_lab.paths`).
PRESET_DIR = CONF_DIR / "report"
PRESETS: dict[str, "ReportPreset"] = {}


@dataclass(frozen=True)
class ReferenceValue:
    """A reference value of ``metric`` for the groups that match ``match``."""

    match: dict[str, str]
    metric: str
    value: float


@dataclass(frozen=True)
class Reference:
    """Reference values shown beside a report's own numbers."""

    label: str = "reference"
    values: tuple[ReferenceValue, ...] = ()

    def lookup(self, group: dict[str, str], metric: str) -> float | None:
        for ref in self.values:
            if ref.metric == metric and all(group.get(k) == v for k, v in ref.match.items()):
                return ref.value
        return None


@dataclass(frozen=True)
class ReportPreset:
    """What a report shows for a task (every field optional)."""

    title: str | None = None
    metrics: list[str] | None = None
    contrast: str | None = None
    reference: Reference | None = None


def register_preset(name: str, preset: ReportPreset) -> None:
    """Make ``preset`` available by ``name`` (e.g. a task's name) to :func:`find_preset`."""
    PRESETS[name] = preset


def _reference(node: Any, where: str) -> Reference:
    if not isinstance(node, dict) or not isinstance(node.get("values", []), list):
        raise ValueError(f"{where}: 'reference' must be a mapping with 'label' and a list "
                         "'values' of {match: {key: value}, metric: NAME, value: NUMBER}")
    values = []
    for i, entry in enumerate(node.get("values", [])):
        ok = (isinstance(entry, dict) and isinstance(entry.get("metric"), str)
              and isinstance(entry.get("match", {}), dict)
              and isinstance(entry.get("value"), (int, float)))
        if not ok:
            raise ValueError(f"{where}: reference.values[{i}] = {entry!r}; expected "
                             "{match: {key: value}, metric: NAME, value: NUMBER}")
        match = {str(k): str(v) for k, v in (entry.get("match") or {}).items()}
        values.append(ReferenceValue(match, entry["metric"], float(entry["value"])))
    return Reference(str(node.get("label", "reference")), tuple(values))


def parse_preset(data: Any, where: str) -> ReportPreset:
    """A preset from the mapping read from a YAML file (``where`` names it in errors)."""
    if data is None:
        return ReportPreset()
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a mapping with keys title, metrics, contrast, "
                         f"reference; got {type(data).__name__}")
    unknown = set(data) - {"title", "metrics", "contrast", "reference", "label", "values"}
    if unknown:
        raise ValueError(f"{where}: unknown keys {sorted(unknown)}; expected title, metrics, "
                         "contrast, reference")
    metrics = data.get("metrics")
    if metrics is not None and not (isinstance(metrics, list)
                                    and all(isinstance(m, str) for m in metrics)):
        raise ValueError(f"{where}: 'metrics' must be a list of metric names, got {metrics!r}")
    if "values" in data:  # a bare reference file: {label, values}
        reference = _reference(data, where)
    else:
        reference = _reference(data["reference"], where) if "reference" in data else None
    return ReportPreset(data.get("title"), metrics, data.get("contrast"), reference)


def load_preset(path: str | Path) -> ReportPreset:
    """Read a preset (or a bare reference) YAML file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"report preset file {path} does not exist")
    return parse_preset(yaml.safe_load(path.read_text()), str(path))


def find_preset(name_or_path: str) -> ReportPreset | None:
    """A preset by file path, registered name or shipped name; None if there is none."""
    if name_or_path in PRESETS:
        return PRESETS[name_or_path]
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.is_file():
        return load_preset(path)
    shipped = PRESET_DIR / f"{name_or_path}.yaml"
    return load_preset(shipped) if shipped.is_file() else None


__all__ = ["Reference", "ReferenceValue", "ReportPreset", "find_preset", "load_preset",
           "parse_preset", "register_preset"]
