"""The jobs of a multirun: the cartesian product of its sweep overrides.

The same expansion as Hydra's basic sweeper (``a=1,2 b=x,y`` -> 4 jobs; ``range(...)``,
``choice(...)``, ``sort``/``shuffle``; the last override of a key wins), written with
Hydra's public override parser only. The project's sweeper (:mod:`hydra_plugins.
emds_lab_plugins`) launches these jobs, and the progress bar counts them.
"""

from __future__ import annotations

import itertools
from typing import Any

from hydra.core.override_parser.overrides_parser import OverridesParser


class UnsupportedSweep(ValueError):
    """A sweep override that is not a list of values (e.g. ``interval(0, 1)``)."""


def sweep_values(overrides: list[str], config_loader: Any = None) -> dict[str, list[str]]:
    """Each key of ``overrides`` with its job overrides, in order: ``{"seed": ["seed=0", ...]}``.

    Parameters
    ----------
    overrides : list of str
        Command-line overrides and ``hydra.sweeper.params`` entries (``key=value``).
    config_loader : optional
        Hydra's config loader, for glob sweeps over config group options.

    Raises
    ------
    UnsupportedSweep
        For sweeps that are not discrete (interval).
    """
    parser = OverridesParser.create(config_loader=config_loader)
    values: dict[str, list[str]] = {}  # a repeated key keeps its place, the last value wins
    for override in parser.parse_overrides(overrides):
        key = override.get_key_element()
        if override.is_sweep_override():
            if not override.is_discrete_sweep():
                raise UnsupportedSweep(f"'{override.input_line}': only lists of values can be "
                                       "swept here (not interval sweeps)")
            values[key] = [f"{key}={v}" for v in override.sweep_string_iterator()]
        else:
            values[key] = [f"{key}={override.get_value_element_as_str()}"]
    return values


def jobs_of(values: dict[str, list[str]]) -> list[list[str]]:
    """The overrides of every job of :func:`sweep_values`, in launch order (the last key
    varies fastest)."""
    return [list(job) for job in itertools.product(*values.values())]


def sweep_jobs(overrides: list[str], config_loader: Any = None) -> list[list[str]]:
    """The overrides of every job of a multirun, in launch order."""
    return jobs_of(sweep_values(overrides, config_loader))


def representative_jobs(values: dict[str, list[str]]) -> list[int]:
    """Indices (into :func:`sweep_jobs` order) of a few jobs that use every swept value.

    For each key, every distinct value appears in at least one chosen job, except keys whose
    values are all numbers (seeds, gains): their first and last value and the first integer
    and the first non-integer among them (``seed=0,1.5,2`` checks 1.5). Composition errors
    come from a value (an unknown option, a wrong type), so checking these jobs finds them
    without composing all of a 300-job study.
    """
    keys = list(values)
    sizes = [len(values[k]) for k in keys]
    strides = [1] * len(keys)
    for i in range(len(keys) - 2, -1, -1):
        strides[i] = strides[i + 1] * sizes[i + 1]
    chosen = {0}
    for i, key in enumerate(keys):
        n = sizes[i]
        texts = [v.partition("=")[2] for v in values[key]]
        if all(_is_number(t) for t in texts):
            kinds = {_is_int(t): j for j, t in reversed(list(enumerate(texts)))}
            picks = {0, n - 1, *kinds.values()}
        else:
            picks = set(range(n))
        for j in picks:
            chosen.add(j * strides[i])  # this value, every other key at its first value
    return sorted(chosen)


def _is_int(text: str) -> bool:
    try:
        int(text)
    except ValueError:
        return False
    return True


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


__all__ = ["UnsupportedSweep", "jobs_of", "representative_jobs", "sweep_jobs", "sweep_values"]
