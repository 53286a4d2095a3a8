"""The task interface: what a task adds to the one loop.

A task is chosen by ``task._target_``. It assembles the loop's parts from the config
groups (:meth:`Task.build`, generic by default), may act at every step
(:meth:`Task.on_step`), draws its scene into the log, and computes its metrics and plots.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from emds_lab.ds import EMDS
from emds_lab.types import GroundTruth

from .errors import ConfigError, as_config_error, is_input_error
from .loop import LoopParts, Step, Trajectory, run_loop


def build_component(cfg: DictConfig, key: str, **kwargs: Any) -> Any:
    """Instantiate ``cfg[key]`` by its ``_target_``.

    Raises
    ------
    ConfigError
        When the builder rejects its input (:func:`~emds_lab.tasks.errors.is_input_error`)
        or the ``_target_`` does not exist, with the key named.
    Exception
        Any other error of the builder, unchanged (a failure of the run, not of the config).
    """
    node = cfg.get(key)
    if node is None:
        return None
    try:
        return instantiate(node, _convert_="all", **kwargs)
    except InstantiationException as err:  # Hydra wraps the builder's error
        cause = err.__cause__
        if cause is None or str(err).startswith("Error locating target"):
            raise ConfigError(f"{key}._target_: {' '.join(str(err).split())}") from None
        if is_input_error(cause):
            raise as_config_error(cause, key) from cause
        raise cause from None
    except Exception as err:
        if is_input_error(err):
            raise as_config_error(err, key) from err
        raise


def check_parts(parts: LoopParts, x0: np.ndarray | None) -> None:
    """Dimensions that only the built parts know (e.g. of a learned model), before the loop.

    Raises
    ------
    ConfigError
        ``task.x0`` against the dynamics' dimension, ``hs_model.input_dim`` against the
        signal's.
    """
    dim = getattr(parts.ds, "dim", None)
    if x0 is not None and dim is not None and np.shape(x0) != (dim,):
        raise ConfigError("task.x0", f"{dim} values (the dimension of the dynamics)",
                          np.asarray(x0).tolist())
    activation = getattr(parts.ds, "activation", None)
    input_dim = getattr(activation, "input_dim", None)
    signal_dim = getattr(parts.signal, "dim", None)
    if input_dim is not None and signal_dim is not None and input_dim != signal_dim:
        raise ConfigError("hs_model.input_dim",
                          f"{signal_dim} (the dimension of the signal s)", input_dim)


def build_ds(cfg: DictConfig) -> EMDS:
    """The EMDS from the ``od``, ``modulation`` and ``hs_model`` groups."""
    return EMDS(build_component(cfg, "od"), build_component(cfg, "modulation"),
                build_component(cfg, "hs_model"))


class Task:
    """Base task: the generic assembly, no per-step logic, no metrics.

    Parameters
    ----------
    name : str
    duration : float
        Seconds of plant time.
    """

    def __init__(self, name: str, duration: float, **options: Any) -> None:
        if not (isinstance(duration, (int, float)) and 0 < duration < float("inf")):
            raise ConfigError("task.duration", "a finite number of seconds > 0", duration)
        self.name = name
        self.duration = float(duration)
        self.options = options
        self.run_dir: Path | None = None  # set by the runner (None: no files)
        self.logger: Any = None  # the run's RunLogger, or None

    # --- assembly ------------------------------------------------------------------------
    def build(self, cfg: DictConfig, rng: np.random.Generator) -> LoopParts:
        """Instantiate plant, DS, signal and (optional) estimator from the config groups."""
        return LoopParts(
            plant=build_component(cfg, "plant"),
            ds=build_ds(cfg),
            signal=build_component(cfg, "signal"),
            estimator=build_component(cfg, "estimator"),
        )

    def initial_state(self) -> np.ndarray | None:
        return None

    def execute(self, cfg: DictConfig, rng: np.random.Generator,
                observers: list[Any]) -> tuple[dict[str, Any], Trajectory | None]:
        """Run the task: by default build the parts and run the one loop.

        Returns the metrics and the trajectory (None for tasks without a loop, such as
        the learning tasks). ``observers`` are called at every step (``on_step(step)``)
        after being bound to the parts with ``bind(task, parts)`` if they have it.
        """
        parts = self.build(cfg, rng)
        try:
            check_parts(parts, self.initial_state())
            for observer in observers:
                if hasattr(observer, "bind"):
                    observer.bind(self, parts)
            traj = run_loop(parts, self.duration, self.initial_state(), hook=self,
                            observers=observers, should_stop=self.should_stop)
            return self.metrics(traj, parts), traj
        finally:
            self.close(parts)

    # --- per step ------------------------------------------------------------------------
    def on_step(self, step: Step, parts: LoopParts) -> None:
        """Task control logic after s is known and before the DS is evaluated (e.g. the
        attractor from the belief); it must not read the ground truth (default: none)."""

    def on_truth(self, step: Step, truth: GroundTruth, parts: LoopParts) -> None:
        """Metrics, termination state and scripted teachers from the plant's true state,
        after :meth:`on_step` (default: none)."""

    def log_scene(self, logger: Any, step: Step, parts: LoopParts) -> None:
        """Write frames and shapes of this step to the log (default: none)."""

    def should_stop(self, step: Step) -> bool:
        return False

    # --- results -------------------------------------------------------------------------
    def metrics(self, traj: Trajectory, parts: LoopParts | None = None) -> dict[str, Any]:
        return {"duration": float(traj.t[-1])}

    def plots(self, traj: Trajectory, out_dir: Path, cfg: DictConfig | None = None) -> list[Path]:
        return []

    def animate(self, traj: Trajectory, path: Path, cfg: DictConfig | None = None) -> Path:
        """Write an animated GIF of the run to ``path`` (``emds-lab-replay --animate``).

        Raises
        ------
        ValueError
            For a task without an animation (the default).
        """
        raise ValueError(f"task {self.name!r} ({type(self).__name__}) has no animation; "
                         "--animate draws Experiment 1 (search_grasp) and the rollouts "
                         "(fig1a-fig1d, rollout)")

    def close(self, parts: LoopParts) -> None:
        parts.plant.close()


def resolved_yaml(cfg: DictConfig) -> str:
    return OmegaConf.to_yaml(cfg, resolve=True)
