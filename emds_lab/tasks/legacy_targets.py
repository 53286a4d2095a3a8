"""Component names (``_target_``) that older logs use, and the names they have now.

The paper's experiments moved from ``emds_lab.tasks`` to ``emds_lab.experiments``; a log
written before the move still names e.g. ``emds_lab.tasks.search_grasp.SearchGraspTask``.
:func:`upgrade_targets` renames exactly the entries of :data:`LEGACY_TARGETS` (nothing is
matched by prefix), so such a log replays and passes the usual target check;
:func:`with_old_names` goes the other way, for the sweep's resume check
(:func:`emds_lab.sweep.trial.legacy_config_hash`).
"""

from __future__ import annotations

import logging
from typing import Any

from omegaconf import DictConfig, ListConfig

log = logging.getLogger(__name__)

_EXP1 = "emds_lab.experiments.exp1"
_EXP2 = "emds_lab.experiments.exp2"

#: old ``_target_`` -> current ``_target_``
LEGACY_TARGETS: dict[str, str] = {
    "emds_lab.tasks.schemas_exp1.approach_modulation": f"{_EXP1}.components.approach_modulation",
    "emds_lab.tasks.search_grasp.particle_filter": f"{_EXP1}.search_grasp.particle_filter",
    "emds_lab.tasks.search_grasp.SearchGraspTask": f"{_EXP1}.search_grasp.SearchGraspTask",
    "emds_lab.tasks.teach_hs.TeachHsTask": f"{_EXP1}.teach_hs.TeachHsTask",
    "emds_lab.tasks.components_exp2.over_obstacle_modulation":
        f"{_EXP2}.components.over_obstacle_modulation",
    "emds_lab.tasks.components_exp2.deflected_od": f"{_EXP2}.components.deflected_od",
    "emds_lab.tasks.components_exp2.lateral_modulation": f"{_EXP2}.components.lateral_modulation",
    "emds_lab.tasks.obstacles.AvoidOverTask": f"{_EXP2}.obstacles.AvoidOverTask",
    "emds_lab.tasks.obstacles.NavigateAngleTask": f"{_EXP2}.obstacles.NavigateAngleTask",
    "emds_lab.tasks.obstacles_teach.TeachAvoidOverTask":
        f"{_EXP2}.obstacles_teach.TeachAvoidOverTask",
    "emds_lab.tasks.obstacles_teach.TeachNavigateAngleTask":
        f"{_EXP2}.obstacles_teach.TeachNavigateAngleTask",
}


_OLD_NAMES: dict[str, str] = {new: old for old, new in LEGACY_TARGETS.items()}


def current_target(target: str) -> str:
    """The current name of ``target`` (itself if it was never renamed)."""
    return LEGACY_TARGETS.get(target, target)


def upgrade_targets(cfg: DictConfig) -> DictConfig:
    """Rename, in place, every legacy ``_target_`` in ``cfg``; returns ``cfg``."""
    def visit(node: Any, path: str) -> None:
        if isinstance(node, DictConfig):
            if "_target_" in node:
                old = node.get("_target_")
                if isinstance(old, str) and old in LEGACY_TARGETS:
                    node["_target_"] = LEGACY_TARGETS[old]
                    log.info("%s: legacy target %s -> %s", path or "<root>", old, node["_target_"])
            for key in node.keys():
                visit(node.get(key), f"{path}.{key}" if path else str(key))
        elif isinstance(node, ListConfig):
            for i, item in enumerate(node):
                visit(item, f"{path}[{i}]")

    visit(cfg, "")
    return cfg


def with_old_names(data: Any) -> tuple[Any, bool]:
    """A copy of a plain (resolved) config container with every renamed ``_target_`` under
    its old name, and whether any was renamed: what the config looked like before the move
    (the sweep's resume check compares config hashes recorded then)."""
    if isinstance(data, dict):
        renamed = False
        out = {}
        for key, value in data.items():
            if key == "_target_" and isinstance(value, str) and value in _OLD_NAMES:
                out[key], renamed = _OLD_NAMES[value], True
            else:
                out[key], sub = with_old_names(value)
                renamed = renamed or sub
        return out, renamed
    if isinstance(data, list):
        items = [with_old_names(v) for v in data]
        return [v for v, _ in items], any(r for _, r in items)
    return data, False
