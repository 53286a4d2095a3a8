"""``emds-lab``: the Hydra app that runs one task (or a sweep with ``-m``)."""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig
from threadpoolctl import threadpool_limits

import emds_lab.experiments  # noqa: F401  (registers the experiments' config schemas)
from emds_lab.paths import CONF_DIR
from emds_lab.sweep import run_trial
from emds_lab.sweep.progress import TrialProgress
from emds_lab.tasks.runner import run_task
from emds_lab.tasks.schemas import ConfigError

log = logging.getLogger("emds_lab.cli")


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def _app(cfg: DictConfig) -> dict:
    # The models use small matrices: BLAS threads only contend (10-20x slower on 2 cores).
    # Set here, not in main(): submitit and ray workers call _app directly.
    with threadpool_limits(limits=1, user_api="blas"):
        return _run(cfg)


def _run(cfg: DictConfig) -> dict:
    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    if hydra_cfg.mode == RunMode.MULTIRUN:
        # Sweep trial: skip it if already complete for this config; a failure is recorded
        # in its run dir and raised as TrialFailed, so the launcher goes on with the others.
        outcome = run_trial(cfg, run_dir, lambda c, d: run_task(c, d).metrics,
                            list(hydra_cfg.overrides.task), label=str(hydra_cfg.job.num))
        print(json.dumps({"run_dir": str(run_dir), "trial": outcome.status, **outcome.metrics}))
        return outcome.metrics
    duration = cfg.task.get("duration")
    progress = TrialProgress(float(duration), desc=str(cfg.task.get("name"))) \
        if isinstance(duration, (int, float)) else None  # drawn in a terminal only
    try:
        result = run_task(cfg, run_dir, observers=[progress] if progress else [])
    except ConfigError as err:
        log.error("%s", err)
        print(f"emds-lab: config error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    finally:
        if progress is not None:
            progress.close()
    print(json.dumps({"run_dir": str(run_dir), **result.metrics}))
    return result.metrics


def main() -> None:
    if not (CONF_DIR / "config.yaml").is_file():
        sys.exit(f"emds-lab: config directory {CONF_DIR} not found; install emds_lab from a "
                 "source checkout with 'pip install -e .'")
    _app()


if __name__ == "__main__":
    main()
