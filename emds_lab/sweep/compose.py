"""Compose the jobs of a sweep once per structure, not once per job.

A sweep such as Experiment 1's (``object x condition x seed``) has 300 jobs but only 6
different config *structures*: the jobs of one ``object, condition`` pair differ only in
plain values (``seed=3``). Hydra composes every job from scratch (defaults tree, merges,
about 0.12 s a job here). :class:`TemplateConfigLoader` composes the first job of each
structure with Hydra, keeps it, and makes the others from a copy by applying their value
overrides as Hydra applies them (``OmegaConf.update(cfg, key, value, merge=True)`` on the
struct-mode config, which checks the schema's types) and by setting the Hydra fields that
name the overrides (``hydra.overrides.task``, ``hydra.job.override_dirname``).

A *value override* is ``key=value`` with a scalar value on a key that is not a config group
(not in ``hydra.runtime.choices``), not ``hydra.*``, without ``+``/``~``/``@``; every other
override is part of the structure. Anything unusual, or any error, goes to Hydra's own
composition, so errors read as Hydra's. tests/sweep/test_sweeper.py checks that every job's
config equals Hydra's composition of it.
"""

from __future__ import annotations

import copy
import logging
import re
from collections import OrderedDict
from typing import Any, Optional

from hydra.core.config_loader import ConfigLoader
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import Override
from omegaconf import DictConfig, OmegaConf, open_dict

log = logging.getLogger(__name__)

#: Composed templates kept per process (a loky worker serves many jobs of one sweep).
_TEMPLATES: OrderedDict[tuple, DictConfig] = OrderedDict()
MAX_TEMPLATES = 64
SCALARS = (str, int, float, bool, type(None))


def _is_value_override(override: Override, groups: set[str]) -> bool:
    key = override.key_or_group
    return (override.package is None and not override.is_hydra_override()
            and not (override.is_add() or override.is_delete() or override.is_force_add())
            and not override.is_sweep_override() and "/" not in key and key not in groups
            and isinstance(override.value(), SCALARS))


def _override_dirname(overrides: list[Override], cfg: DictConfig) -> str:
    """``hydra.job.override_dirname`` exactly as Hydra computes it from the app overrides."""
    settings = cfg.hydra.job.config.override_dirname
    exclude = list(settings.exclude_keys)
    lines = sorted(o.input_line for o in overrides if o.key_or_group not in exclude)
    return re.sub("[=]", settings.kv_sep, settings.item_sep.join(lines))


class TemplateConfigLoader(ConfigLoader):
    """A Hydra config loader whose :meth:`load_sweep_config` reuses composed templates.

    Every other method is the wrapped loader's. It pickles as the wrapped loader does (the
    templates stay in the process that made them).
    """

    def __init__(self, delegate: ConfigLoader) -> None:
        self.delegate = delegate
        self.stats = {"composed": 0, "from_template": 0}

    def load_sweep_config(self, master_config: DictConfig,
                          sweep_overrides: list[str]) -> DictConfig:
        try:
            fast = self._from_template(master_config, list(sweep_overrides))
        except Exception as err:  # anything unusual: Hydra's own composition and errors
            log.debug("composing %s with Hydra: %s", sweep_overrides, err)
            fast = None
        if fast is not None:
            return fast
        self.stats["composed"] += 1
        return self.delegate.load_sweep_config(master_config, list(sweep_overrides))

    def _from_template(self, master: DictConfig, overrides: list[str]) -> Optional[DictConfig]:
        parsed = OverridesParser.create().parse_overrides(overrides)
        groups = set(OmegaConf.select(master, "hydra.runtime.choices", default={}) or {})
        values = [o for o in parsed if _is_value_override(o, groups)]
        structure = tuple(o.input_line for o in parsed if o not in values)
        key = (master.hydra.job.config_name, tuple(master.hydra.overrides.hydra),
               tuple(master.hydra.overrides.task), structure,
               tuple(o.key_or_group for o in values))
        template = _TEMPLATES.get(key)
        if template is None:
            template = self.delegate.load_sweep_config(master, overrides)
            self.stats["composed"] += 1
            choices = set(template.hydra.runtime.choices)
            if any(o.key_or_group in choices for o in values):
                return template  # a "value" key is a group after all: no template
            _TEMPLATES[key] = template
            while len(_TEMPLATES) > MAX_TEMPLATES:
                _TEMPLATES.popitem(last=False)
            return copy.deepcopy(template)
        cfg = copy.deepcopy(template)
        self.stats["from_template"] += 1
        for override in values:
            OmegaConf.update(cfg, override.key_or_group, override.value(), merge=True)
        app = [o for o in parsed if not o.is_hydra_override()]
        with open_dict(cfg.hydra):
            cfg.hydra.overrides.task = [o.input_line for o in app]
            cfg.hydra.job.override_dirname = _override_dirname(app, cfg)
        OmegaConf.copy_cache(from_config=master, to_config=cfg)
        return cfg

    # The rest of the ConfigLoader interface: the wrapped loader's.
    def load_configuration(self, *args: Any, **kwargs: Any) -> DictConfig:
        return self.delegate.load_configuration(*args, **kwargs)

    def get_search_path(self) -> Any:
        return self.delegate.get_search_path()

    def get_sources(self) -> Any:
        return self.delegate.get_sources()

    def list_groups(self, parent_name: str) -> Any:
        return self.delegate.list_groups(parent_name)

    def get_group_options(self, *args: Any, **kwargs: Any) -> Any:
        return self.delegate.get_group_options(*args, **kwargs)

    def compute_defaults_list(self, *args: Any, **kwargs: Any) -> Any:
        return self.delegate.compute_defaults_list(*args, **kwargs)


def clear_templates() -> None:
    """Forget every composed template of this process."""
    _TEMPLATES.clear()


__all__ = ["TemplateConfigLoader", "clear_templates"]
