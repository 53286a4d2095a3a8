"""The limits of what a config may ask for: simulated time, steps, memory, magnitudes.

Checked on the resolved, plain config before anything is built or allocated, so that a
value too large for the machine is one :class:`~emds_lab.tasks.errors.ConfigError` naming
its key, the bound and the value, not a run that exhausts the memory or never ends:

* simulated time at most :data:`MAX_DURATION_S` (``task.duration``); time steps
  (``plant.dt``, ``plant.world.dt``, ``plant.plant.control_period``) at least
  :data:`MIN_DT_S`, at most ``task.duration``, and at most :data:`MAX_STEPS` of them;
* memory: the loop records every step (the plant's schema declares the bytes of a step,
  ``_step_bytes_``), and a schema declares the memory its counts size
  (``_memory_ = {"n_particles": BYTES_PER_POSE}``, bytes per unit); their sum must stay
  under :data:`MEMORY_LIMIT_BYTES`;
* magnitudes: every number but a seed within :data:`MAX_MAGNITUDE` (positions in m,
  gains, times in s), so that the products a builder forms (``A @ x``) stay finite.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

from .checks import Check, _get, _is_number, declared
from .errors import ConfigError

#: Longest simulated time of a run in seconds, one hour.
MAX_DURATION_S = 3600.0
#: Shortest time step (s) of a plant or its physics.
MIN_DT_S = 1e-5
#: Most steps of a run at any one time step (``task.duration / dt``).
MAX_STEPS = 10_000_000
#: Memory a run may ask for in bytes, 2 GiB.
MEMORY_LIMIT_BYTES = 2 * 2**30
#: Memory of one recorded loop step (the trajectory's rows: state, signal, extras) of a
#: plant whose schema declares none (``_step_bytes_``).
BYTES_PER_STEP = 4 * 2**10
#: Memory of one pose a particle filter scores at once (a particle or a recovery
#: candidate): its distances, closest points, normals and likelihood terms per link.
BYTES_PER_POSE = 4 * 2**10
#: Largest magnitude of a config number (positions in m, gains, times in s).
MAX_MAGNITUDE = 1e6

#: The time steps of the plants: of the loop (``plant.dt``, ``plant.plant.control_period``)
#: and of the physics (``plant.world.dt``).
DT_KEYS = ("plant.dt", "plant.world.dt", "plant.plant.control_period")
#: Names of the numbers without a magnitude bound (a seed only names a random stream).
UNBOUNDED_NAMES = ("seed",)


def _gib(n_bytes: float) -> str:
    return f"{n_bytes / 2**30:.3g} GiB"


def check_limits(cfg: Mapping, schemas: Mapping[str, type]) -> None:
    """Refuse a resolved, plain config that exceeds a limit (see the module docstring).

    Parameters
    ----------
    cfg : mapping
        The resolved config, plain values (every number already finite).
    schemas : mapping of str to type
        The component schemas by ``_target_`` (their ``_memory_`` declarations).

    Raises
    ------
    ConfigError
        Naming the key, the bound and the value.
    """
    duration = check_time(cfg)
    check_memory(cfg, schemas, duration)
    check_magnitudes(cfg)


def check_time(cfg: Mapping) -> float | None:
    """Bound ``task.duration`` and the time steps; the duration (s), if the task has one."""
    task = cfg.get("task") if isinstance(cfg.get("task"), Mapping) else {}
    duration = task.get("duration")
    if "duration" in task:
        Check(lambda v: _is_number(v) and 0 < v <= MAX_DURATION_S,
              f"a number of seconds > 0 and <= {MAX_DURATION_S:g} (at most one hour simulated)")(
            "task.duration", duration)
    for key in DT_KEYS:
        dt = _get(cfg, key)
        if dt is None:
            continue
        Check(lambda v: _is_number(v) and v >= MIN_DT_S, f"a time step >= {MIN_DT_S:g} s")(
            key, dt)
        if _is_number(duration):
            if dt > duration:
                raise ConfigError(key, f"a time step <= task.duration ({duration} s)", dt)
            if duration / dt > MAX_STEPS:
                raise ConfigError(key, f"a time step >= task.duration / {MAX_STEPS} = "
                                  f"{duration / MAX_STEPS:.3g} s (at most {MAX_STEPS} steps)",
                                  dt)
    return duration if _is_number(duration) else None


def loop_step(cfg: Mapping) -> tuple[str, float] | None:
    """The key and value of the loop's time step: ``plant.dt`` (kinematic), else the
    PyBullet plant's ``plant.plant.control_period`` (its default when not set)."""
    plant = cfg.get("plant")
    if not isinstance(plant, Mapping):
        return None
    if _is_number(plant.get("dt")):
        return "plant.dt", float(plant["dt"])
    inner = plant.get("plant")
    if isinstance(plant.get("world"), Mapping) or isinstance(inner, Mapping):
        period = inner.get("control_period") if isinstance(inner, Mapping) else None
        if period is None:
            from emds_lab.sim.plant import PlantConfig

            period = PlantConfig.control_period
        if _is_number(period):
            return "plant.plant.control_period", float(period)
    return None


def _components(node: Any, path: str, schemas: Mapping[str, type]
                ) -> Iterator[tuple[str, Mapping, type]]:
    """Every ``(key, node, schema)`` of a registered component in a plain config."""
    if isinstance(node, Mapping):
        schema = schemas.get(node.get("_target_")) if "_target_" in node else None
        if schema is not None:
            yield path, node, schema
        for key, value in node.items():
            yield from _components(value, f"{path}.{key}" if path else str(key), schemas)
    elif isinstance(node, list):
        for i, item in enumerate(node):
            yield from _components(item, f"{path}[{i}]", schemas)


def memory_estimate(cfg: Mapping, schemas: Mapping[str, type], duration: float | None
                    ) -> dict[str, tuple[Any, float, str]]:
    """Key -> (value, estimated bytes, how) of every config value that sizes an allocation:
    the loop's time step (the recorded trajectory, ``_step_bytes_`` of the plant's schema
    per step) and the counts the schemas declare in ``_memory_``."""
    parts: dict[str, tuple[Any, float, str]] = {}
    step = loop_step(cfg)
    if duration is not None and step is not None and step[1] > 0:
        plant = cfg["plant"]
        schema = schemas.get(plant.get("_target_"))
        per_step = getattr(schema, "_step_bytes_", BYTES_PER_STEP)
        n = duration / step[1]
        parts[step[0]] = (step[1], n * per_step,
                          f"{n:.0f} steps of {per_step / 2**10:g} KiB")
    for path, node, schema in _components(cfg, "", schemas):
        for key, per_unit in declared(schema, "_memory_").items():
            value = node.get(key)
            if value is None:
                continue
            where = f"{path}.{key}" if path else key
            if not _is_number(value) or value < 0:
                raise ConfigError(where, "a count >= 0", value)
            parts[where] = (value, float(value) * per_unit,
                            f"{value} of {per_unit / 2**10:g} KiB")
    return parts


def check_memory(cfg: Mapping, schemas: Mapping[str, type], duration: float | None) -> None:
    """Refuse a config whose estimated memory exceeds :data:`MEMORY_LIMIT_BYTES`."""
    parts = memory_estimate(cfg, schemas, duration)
    total = sum(n_bytes for _, n_bytes, _ in parts.values())
    if total <= MEMORY_LIMIT_BYTES:
        return
    key, (value, _, _) = max(parts.items(), key=lambda kv: kv[1][1])
    listed = ", ".join(f"{k}: {how}" for k, (_, _, how) in parts.items())
    raise ConfigError(key, f"a value whose run fits in {_gib(MEMORY_LIMIT_BYTES)} of memory "
                      f"(estimated {_gib(total)}; {listed})", value)


def check_magnitudes(node: Any, path: str = "") -> None:
    """Refuse a number (but a seed) of magnitude above :data:`MAX_MAGNITUDE`."""
    if isinstance(node, Mapping):
        for key, value in node.items():
            if key not in UNBOUNDED_NAMES:
                check_magnitudes(value, f"{path}.{key}" if path else str(key))
    elif isinstance(node, (list, tuple)):
        for i, item in enumerate(node):
            check_magnitudes(item, f"{path}[{i}]")
    elif _is_number(node) and not abs(node) <= MAX_MAGNITUDE:
        raise ConfigError(path, f"a number of magnitude <= {MAX_MAGNITUDE:g} (positions in m, "
                          "gains, times in s)", node)


__all__ = ["BYTES_PER_POSE", "BYTES_PER_STEP", "MAX_DURATION_S", "MAX_MAGNITUDE", "MAX_STEPS",
           "MEMORY_LIMIT_BYTES", "MIN_DT_S", "check_limits", "loop_step", "memory_estimate"]
