"""Hydra callback that shows sweep progress and makes Ctrl-C / SIGTERM stop the sweep
cleanly (registered in ``conf/config.yaml``; see :mod:`emds_lab.sweep.interrupt`).

::

    hydra:
      callbacks:
        sweep_progress:
          _target_: emds_lab.sweep.callbacks.SweepProgress

Hydra pickles its callbacks to launcher workers, so this class holds no state: the monitor
lives in :mod:`emds_lab.sweep.progress` in the sweep process only.
"""

from __future__ import annotations

import logging
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from .interrupt import install_sweep_handlers
from .progress import start_monitor, stop_monitor

log = logging.getLogger(__name__)


def resume_command(config: DictConfig) -> str:
    """The command line that reruns this multirun into the same sweep directory."""
    overrides = OmegaConf.to_container(config.hydra.overrides.task, resolve=False)
    hydra_overrides = [o for o in OmegaConf.to_container(config.hydra.overrides.hydra,
                                                         resolve=False)
                       if not str(o).startswith(("hydra.sweep.dir=", "hydra.mode="))]
    args = [*(str(o) for o in overrides), *(str(o) for o in hydra_overrides),
            f"hydra.sweep.dir={config.hydra.sweep.dir}"]
    return "emds-lab -m " + " ".join(f"'{a}'" if any(c in a for c in " ()[]{}*,") else a
                                     for a in args)


class SweepProgress(Callback):
    """Starts the sweep monitor when a multirun starts and stops it when it ends."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        resume = resume_command(config)
        log.info("to resume this sweep later (completed trials are skipped): %s", resume)
        install_sweep_handlers(config.hydra.sweep.dir, resume)  # Ctrl-C / SIGTERM: clean stop
        start_monitor(config)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        stop_monitor()


__all__ = ["SweepProgress", "resume_command"]
