"""``hydra/sweeper=emds``: Hydra's basic sweep, without composing every job first.

Hydra's basic sweeper composes the config of every job in the sweep process before it
launches any (``validate_batch_is_legal``): about 0.12 s a job here, 50 s of silence for
the 300 trials of Experiment 1, and the launcher composes each job again in its worker.
This sweeper expands the same cartesian product (:mod:`emds_lab.sweep.expand`), checks the
configs of a few representative jobs that together use every swept value
(``check: representative``, the default; ``check: all`` composes every job as Hydra does;
``check: none`` skips it), then hands the jobs to the launcher, which composes each job in
its own worker, in parallel, and (``compose: template``, the default) composes each
config structure once per worker and the other jobs of it from a copy
(:mod:`emds_lab.sweep.compose`); ``compose: hydra`` composes every job as Hydra does.
"""

import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from hydra.core.config_store import ConfigStore
from hydra.core.plugins import Plugins
from hydra.core.utils import JobReturn
from hydra.plugins.launcher import Launcher
from hydra.plugins.sweeper import Sweeper
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf

from emds_lab.sweep.compose import TemplateConfigLoader
from emds_lab.sweep.expand import jobs_of, representative_jobs, sweep_values

log = logging.getLogger(__name__)

CHECKS = ("representative", "all", "none")
COMPOSE = ("template", "hydra")


@dataclass
class EMDSSweeperConf:
    _target_: str = "hydra_plugins.emds_lab_plugins.emds_sweeper.EMDSSweeper"
    max_batch_size: Optional[int] = None  # jobs handed to the launcher at once (None: all)
    params: Optional[Dict[str, str]] = None  # sweep values set in config files
    check: str = "representative"  # which job configs to compose before launching
    compose: str = "template"  # template: compose once per structure (emds_lab.sweep.compose)


ConfigStore.instance().store(group="hydra/sweeper", name="emds", node=EMDSSweeperConf,
                             provider="emds_lab")


class EMDSSweeper(Sweeper):
    """Cartesian-product sweeper (as Hydra's basic one) with a cheap up-front config check."""

    def __init__(self, max_batch_size: Optional[int] = None,
                 params: Optional[Dict[str, str]] = None, check: str = "representative",
                 compose: str = "template") -> None:
        super().__init__()
        if check not in CHECKS:
            raise ValueError(f"hydra.sweeper.check must be one of {list(CHECKS)}, got {check!r}")
        if compose not in COMPOSE:
            raise ValueError(f"hydra.sweeper.compose must be one of {list(COMPOSE)}, got "
                             f"{compose!r}")
        self.compose = compose
        if max_batch_size is not None and max_batch_size <= 0:
            raise ValueError(f"hydra.sweeper.max_batch_size must be > 0, got {max_batch_size}")
        self.max_batch_size, self.params, self.check = max_batch_size, dict(params or {}), check
        self.hydra_context: Optional[HydraContext] = None
        self.config: Optional[DictConfig] = None
        self.launcher: Optional[Launcher] = None

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction,
              config: DictConfig) -> None:
        if self.compose == "template":  # the launcher's workers compose through it too
            hydra_context = HydraContext(
                config_loader=TemplateConfigLoader(hydra_context.config_loader),
                callbacks=hydra_context.callbacks)
        self.hydra_context, self.config = hydra_context, config
        self.launcher = Plugins.instance().instantiate_launcher(
            hydra_context=hydra_context, task_function=task_function, config=config)

    def sweep(self, arguments: List[str]) -> List[Sequence[JobReturn]]:
        assert self.config is not None and self.launcher is not None
        assert self.hydra_context is not None
        overrides = [f"{k}={v}" for k, v in self.params.items()] + list(arguments)
        values = sweep_values(overrides, self.hydra_context.config_loader)
        jobs = jobs_of(values)
        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        OmegaConf.save(self.config, sweep_dir / "multirun.yaml")
        self._check(jobs, values)
        size = self.max_batch_size or max(1, len(jobs))
        returns: List[Sequence[JobReturn]] = []
        for start in range(0, len(jobs), size):
            results = self.launcher.launch(jobs[start:start + size], initial_job_idx=start)
            for result in results:
                _ = result.return_value  # re-raises a job's exception, as the basic sweeper
            returns.append(results)
        return returns

    def _check(self, jobs: List[List[str]], values: Dict[str, List[str]]) -> None:
        if self.check == "none" or not jobs:
            return
        picked = (range(len(jobs)) if self.check == "all" else representative_jobs(values))
        tic = time.perf_counter()
        self.validate_batch_is_legal([jobs[i] for i in picked])
        log.debug("composed %d of %d job configs in %.2f s", len(picked), len(jobs),
                  time.perf_counter() - tic)


__all__ = ["EMDSSweeper", "EMDSSweeperConf"]
