"""Random values in every typed config group either run or give a config error.

Never a traceback (any exception but a config error), never NaN in the output. Each
context is composed once; the random values are then set the way a command-line override
sets them (OmegaConf assignment, which applies the schema's types), then the config is
validated, and what passes is built (and for the kinematic Fig. 1 task, run).
"""

from __future__ import annotations

import copy
import dataclasses
import json
import typing
from functools import lru_cache

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from emds_lab.paths import CONF_DIR
from emds_lab.tasks.base import build_component, build_ds
from emds_lab.tasks.errors import ConfigError
from emds_lab.tasks.limits import (
    MAX_DURATION_S,
    MAX_MAGNITUDE,
    MAX_STEPS,
    MEMORY_LIMIT_BYTES,
    MIN_DT_S,
    memory_estimate,
)
from emds_lab.tasks.runner import run_task
from emds_lab.tasks.schemas import SCHEMAS
from emds_lab.tasks.validation import validate

# (context overrides, the group key whose values are drawn); the kinematic tasks run
CASES = [
    (["task=fig1a", "task.duration=0.2"], "od"),
    (["task=fig1a", "task.duration=0.2"], "modulation"),
    (["task=rollout", "task.duration=0.2", "hs_model=constant"], "hs_model"),
    (["task=fig1a", "task.duration=0.2"], "hs_model"),
    (["task=rollout", "task.duration=0.2", "hs_model=logistic"], "hs_model"),
    (["task=rollout", "task.duration=0.2", "hs_model=table", "hs_model.s=[0,1]",
      "hs_model.h=[1,0]"], "hs_model"),
    (["task=rollout", "task.duration=0.2", "hs_model=gp"], "hs_model"),
    (["task=rollout", "task.duration=0.2", "signal=constant"], "signal"),
    (["task=rollout", "task.duration=0.2", "signal=step"], "signal"),
    (["task=rollout", "task.duration=0.2", "signal=ramp"], "signal"),
    (["task=fig1a", "task.duration=0.2"], "signal"),
    (["task=rollout", "task.duration=0.2", "signal=table", "signal.t=[0,1]", "signal.s=[0,1]"],
     "signal"),
    (["task=fig1a", "task.duration=0.2"], "plant"),
    (["task=fig1a", "task.duration=0.2"], "task"),
    (["task=rollout", "task.duration=0.2", "modulation=none"], "modulation"),
    (["task=fig1a", "task.duration=0.2"], "log"),
    (["task=search_grasp"], "modulation"),
    (["task=search_grasp"], "signal"),
    (["task=search_grasp"], "estimator"),
    (["task=search_grasp"], "task"),
    (["task=teach_hs_exp1"], "task"),
    (["task=avoid_over"], "signal"),
    (["task=avoid_over"], "modulation"),
    (["task=avoid_over"], "task"),
    (["task=navigate_angle"], "signal"),
    (["task=navigate_angle"], "od"),
    (["task=navigate_angle"], "modulation"),
    (["task=navigate_angle"], "task"),
    (["task=teach_avoid_over"], "task"),
]
PURE_GROUPS = {"od", "modulation", "hs_model", "signal", "task"}  # built without the robot


@lru_cache(maxsize=None)
def base_config(overrides: tuple[str, ...]):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=list(overrides))


def numeric_fields(schema: type) -> list[tuple[str, str]]:
    """(field, "number" | "list") of a schema's numeric fields, nested typed groups too."""
    hints = typing.get_type_hints(schema)
    found = []
    for f in dataclasses.fields(schema):
        hint = hints.get(f.name)
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        base = args[0] if typing.get_origin(hint) is typing.Union and len(args) == 1 else hint
        if base in (float, int) or (base is typing.Any and f.name in ("A", "length_scale")):
            found.append((f.name, "number"))
        elif typing.get_origin(base) in (list, tuple):
            found.append((f.name, "list"))
        elif dataclasses.is_dataclass(base):
            found += [(f"{f.name}.{k}", kind) for k, kind in numeric_fields(base)]
    return found


def schema_of(cfg, group: str) -> type:
    if group == "log":
        from emds_lab.tasks.schemas import LogConf
        return LogConf
    return SCHEMAS[cfg[group]["_target_"]]


#: A drawn config that is valid but long (an hour at plant.dt=1e-3) is validated, not run:
#: the property is about the checks, and a valid long run is just a long run.
MAX_RUN_STEPS = 20_000


def n_steps(cfg) -> float:
    return float(cfg.task.duration) / float(cfg.plant.dt)


numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -1.0, 1e-9, 0.01, 0.5, 1.0, 3.0, 1e9]),
    st.integers(-3, 12),
)
values = st.one_of(numbers, st.lists(numbers, max_size=4))


@pytest.mark.parametrize("context,group", CASES, ids=[f"{c[0]}:{g}" for c, g in CASES])
@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_random_values_run_or_give_a_config_error(context, group, data):
    cfg = copy.deepcopy(base_config(tuple(context)))
    fields = numeric_fields(schema_of(cfg, group))
    chosen = data.draw(st.lists(st.sampled_from(fields), min_size=1, max_size=3, unique=True))
    for name, kind in chosen:
        value = data.draw(numbers if kind == "number" else values, label=f"{group}.{name}")
        try:
            OmegaConf.update(cfg, f"{group}.{name}", value, merge=False)
        except OmegaConfBaseException:
            return  # refused like a command-line override of the wrong type (exit 2)
    try:
        validate(cfg)
        if context[0] in ("task=fig1a", "task=rollout") and n_steps(cfg) <= MAX_RUN_STEPS:
            metrics = run_task(cfg, run_dir=None).metrics
            json.dumps(metrics, allow_nan=False)  # strict JSON: raises on NaN or inf
            if metrics.get("converged") is False:
                assert metrics["time_to_converge"] is None
        elif group in PURE_GROUPS:
            build_component(cfg, group)
    except ConfigError as err:
        assert "\n" not in str(err)


wide = st.one_of(st.floats(-2e6, 2e6), st.floats(allow_nan=False, allow_infinity=False),
                 st.sampled_from([1e308, -1e308, 1e6, -1e6, 1e6 + 1.0, 1e-5, 1e-6, 0.0]),
                 st.integers(-10**30, 10**30))


@settings(max_examples=30, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(A=wide, x0=st.lists(wide, min_size=2, max_size=2), attractor=st.lists(wide, min_size=2,
       max_size=2), duration=st.one_of(st.floats(0.0, 5000.0), wide),
       dt=st.one_of(st.floats(1e-6, 0.1), wide))
@example(A=1e6, x0=[1e6, -1e6], attractor=[-1e6, 1e6], duration=3600.0, dt=0.005)  # passes
@example(A=1e-6, x0=[0.5, 1e-6], attractor=[0.0, 0.0], duration=10.0, dt=1e-5)  # passes
def test_what_passes_the_limits_stays_finite_and_small(A, x0, attractor, duration, dt):
    """Whatever passes validation keeps the limits, and the dynamics built from it give
    finite velocities (the products the builder forms do not overflow)."""
    cfg = copy.deepcopy(base_config(("task=fig1a",)))
    try:
        for key, value in (("od.A", A), ("task.x0", x0), ("od.attractor", attractor),
                           ("task.duration", duration), ("plant.dt", dt)):
            OmegaConf.update(cfg, key, value, merge=False)
    except OmegaConfBaseException:
        return  # refused like a command-line override of the wrong type (exit 2)
    try:
        validate(cfg)
    except ConfigError as err:
        assert "\n" not in str(err)
        return
    assert 0 < cfg.task.duration <= MAX_DURATION_S and cfg.plant.dt >= MIN_DT_S
    assert cfg.task.duration / cfg.plant.dt <= MAX_STEPS
    assert all(abs(v) <= MAX_MAGNITUDE for v in (cfg.od.A, *cfg.task.x0, *cfg.od.attractor))
    plain = OmegaConf.to_container(cfg, resolve=True)
    estimate = memory_estimate(plain, SCHEMAS, float(cfg.task.duration))
    assert sum(n_bytes for _, n_bytes, _ in estimate.values()) <= MEMORY_LIMIT_BYTES
    try:
        ds = build_ds(cfg)
    except ConfigError as err:  # a builder's own rule (e.g. a stable A)
        assert "\n" not in str(err)
        return
    x = np.array(cfg.task.x0, dtype=float)
    assert np.all(np.isfinite(ds.velocity(x, np.zeros(1))))
