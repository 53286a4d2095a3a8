"""Learning runs as tasks: ``task=learn_od``, ``task=learn_gpmds``, ``task=learn_hs``.

Each fits one model with :mod:`emds_lab.learning`, saves it as an artifact (npz + JSON)
into the run directory, draws it with its demonstrations (or samples), and logs the
demonstrations, the report and the log lines to ``run.mcap``. The artifact is then used by
config: ``od=learned od.path=...``, ``modulation=gp_mds modulation.path=...``,
``hs_model=learned hs_model.path=...``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from emds_lab.learning import (
    fit_gpmds_from_config,
    fit_hs_from_config,
    fit_od_from_config,
    load_demonstrations,
)
from emds_lab.log import foxglove as fg

from .base import Task
from .errors import ConfigError
from .loop import Trajectory

_FITTERS = {"od": fit_od_from_config, "gpmds": fit_gpmds_from_config, "hs": fit_hs_from_config}


class LearnTask(Task):
    """Fit a model from demonstrations or teacher samples (no control loop).

    Parameters
    ----------
    name : str
    kind : {"od", "gpmds", "hs"}
    learn : dict
        The keys of :class:`emds_lab.learning.ODLearnConfig`, ``GPMDSLearnConfig`` or
        ``HsLearnConfig`` (checked there, by name).
    """

    def __init__(self, name: str, kind: str, learn: dict[str, Any], duration: float = 1.0) -> None:
        super().__init__(name, duration)
        if kind not in _FITTERS:
            raise ConfigError(f"task.kind must be one of {sorted(_FITTERS)}, got {kind!r}")
        self.kind = kind
        self.learn = dict(learn)

    def execute(self, cfg: DictConfig, rng: np.random.Generator,
                observers: list[Any]) -> tuple[dict[str, Any], Trajectory | None]:
        try:
            result = _FITTERS[self.kind](self.learn, out_dir=self.run_dir)
        except (ValueError, FileNotFoundError) as err:
            raise ConfigError(f"task ({self.name}): {err}") from err
        if self.logger is not None:
            self._log_demonstrations()
        metrics = {k: v for k, v in result.report.items()
                   if isinstance(v, (int, float, bool, str)) or v is None}
        if result.artifact is not None:
            metrics["artifact"] = str(Path(result.artifact).name)
        return metrics, None

    def _log_demonstrations(self) -> None:
        demos_path = self.learn.get("demos")
        if not demos_path:
            return
        lines = []
        for i, demo in enumerate(load_demonstrations(demos_path)):
            pts = np.zeros((len(demo.pos), 3))
            pts[:, : min(3, demo.pos.shape[1])] = demo.pos[:, :3]
            lines.append(fg.line_strip(pts, (0.2, 0.6, 1.0, 1.0), 0.005))
        self.logger.write("/demonstrations", "foxglove.SceneUpdate", fg.scene_update(
            [fg.scene_entity(0.0, "world", "demonstrations", lines=lines)]), 0.0)
