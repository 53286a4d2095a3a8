"""The animated GIF of a logged run (``emds-lab-replay RUN --animate FILE.gif``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from emds_lab.tasks.animate import gif_path

from .rerun import trajectory_from_log


def animate_run(run_log: Any, path: str | Path, cfg: Any) -> Path:
    """The GIF of a logged run: its task's ``animate`` on the logged trajectory.

    Parameters
    ----------
    run_log : RunLog
    path : Path
        Checked by :func:`gif_path` before anything is drawn.
    cfg : DictConfig
        The log's checked config (:func:`emds_lab.replay.replay_config`).

    Raises
    ------
    ValueError
        A bad path, a log without loop state, or a task without an animation.
    """
    from hydra.utils import instantiate

    path = gif_path(path)
    task = instantiate(cfg.task, _convert_="all")
    return task.animate(trajectory_from_log(run_log), path, cfg)
