"""``emds-lab``: the Hydra app that runs one task (or a sweep with ``-m``)."""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from emds_lab.tasks.runner import run_task
from emds_lab.tasks.schemas import ConfigError

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"
log = logging.getLogger("emds_lab.cli")



@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def _app(cfg: DictConfig) -> dict:
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        result = run_task(cfg, run_dir)
    except ConfigError as err:
        log.error("%s", err)
        print(f"emds-lab: config error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    print(json.dumps({"run_dir": str(run_dir), **result.metrics}))
    return result.metrics


def main() -> None:
    if not (CONF_DIR / "config.yaml").is_file():
        sys.exit(f"emds-lab: config directory {CONF_DIR} not found; install emds_lab from a "
                 "source checkout with 'pip install -e .'")
    _app()


if __name__ == "__main__":
    main()
