"""Every config schema agrees with the signature of the callable its ``_target_`` names.

A schema that repeats a constructor's keys by hand drifts from it (a renamed keyword or a
changed default goes unnoticed until a run). This walks every registered schema: each of
its keys must be a parameter of the target, each default must equal the target's (unless
the target's default is ``None``, a "filled in by the config" placeholder), and every
parameter of the target must be a key, except those the runner passes at build time.
"""

from __future__ import annotations

import dataclasses
import inspect

import pytest
from hydra.utils import get_object

import emds_lab.experiments  # noqa: F401  (registers the experiments' schemas)
from emds_lab.tasks.schemas import SCHEMAS

#: parameters the runner passes when it builds a component, never read from the config
RUNTIME_ARGS = {"plant", "rng"}


def _default(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


@pytest.mark.parametrize("target", sorted(SCHEMAS))
def test_schema_matches_target_signature(target: str) -> None:
    schema = SCHEMAS[target]
    params = inspect.signature(get_object(target)).parameters
    takes_kwargs = any(p.kind is p.VAR_KEYWORD for p in params.values())
    fields = {f.name: f for f in dataclasses.fields(schema) if not f.name.startswith("_")}
    for name, f in fields.items():
        if name not in params:
            assert takes_kwargs, f"{schema.__name__}.{name} is not a parameter of {target}"
            continue
        theirs, ours = params[name].default, _default(f)
        if theirs in (inspect.Parameter.empty, None) or ours in (dataclasses.MISSING, "???"):
            continue
        assert ours == theirs, (f"{schema.__name__}.{name} defaults to {ours!r}, "
                                f"{target} to {theirs!r}")
    missing = [n for n, p in params.items() if n not in fields and n not in RUNTIME_ARGS
               and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)]
    assert not missing, f"{target} takes {missing}, which {schema.__name__} does not declare"


def test_the_walk_covers_the_experiments() -> None:
    assert "emds_lab.signals.contact.ContactTimerSignal" in SCHEMAS
    assert "emds_lab.experiments.exp1.search_grasp.SearchGraspTask" in SCHEMAS
    assert len(SCHEMAS) >= 20
