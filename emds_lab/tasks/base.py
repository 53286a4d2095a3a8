"""The task interface: what a task adds to the one loop.

A task is chosen by ``task._target_``. It assembles the loop's parts from the config
groups (:meth:`Task.build`, generic by default), may act at every step
(:meth:`Task.on_step`), draws its scene into the log, and computes its metrics and plots.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from emds_lab.ds import EMDS
from emds_lab.types import GroundTruth

from .loop import LoopParts, Step, Trajectory, run_loop
from .schemas import ConfigError


def build_component(cfg: DictConfig, key: str, **kwargs: Any) -> Any:
    """Instantiate ``cfg[key]`` by its ``_target_``, re-raising errors with the key named."""
    node = cfg.get(key)
    if node is None:
        return None
    try:
        return instantiate(node, _convert_="all", **kwargs)
    except Exception as err:  # Hydra wraps the real error; surface it with the key
        cause = err.__cause__ or err
        raise ConfigError(f"cannot build '{key}' ({node.get('_target_')}): {cause}") from cause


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
        if not duration > 0:
            raise ConfigError(f"task.duration must be positive, got {duration}")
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

    def close(self, parts: LoopParts) -> None:
        parts.plant.close()


def resolved_yaml(cfg: DictConfig) -> str:
    return OmegaConf.to_yaml(cfg, resolve=True)
