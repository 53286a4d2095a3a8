"""The animated top view of an Experiment 1 trial (``emds-lab-replay RUN --animate``).

Each frame is :func:`~emds_lab.experiments.exp1.plots.draw_search_view` at one step: the
hand's path so far, the particles of the last logged cloud coloured by weight, the true and
estimated outlines of the object and the contacts so far. Frames follow the logged particle
clouds (one per cloud, within the bounds of :mod:`emds_lab.tasks.animate`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from emds_lab.tasks.animate import frame_steps, new_frame_figure, write_gif
from emds_lab.tasks.loop import Trajectory

from .plots import PARTICLES_TOPIC, draw_search_view, search_extent, weight_colormap


def animate_search(traj: Trajectory, path: str | Path, footprint: list[np.ndarray],
                   title: str = "search_grasp") -> Path:
    """Write the trial's top view over time as a GIF.

    Parameters
    ----------
    traj : Trajectory
        See :func:`~emds_lab.experiments.exp1.plots.draw_search_view`.
    path : Path
        The GIF (checked by :func:`~emds_lab.tasks.animate.gif_path`).
    footprint : list of array, shape (m, 2)
        :func:`~emds_lab.experiments.exp1.plots.object_footprint`.
    """
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    if "object_x" not in traj.extra and "estimate_x" not in traj.extra:
        raise ValueError("the log's loop state has neither the object's nor the estimated "
                         "pose (object_x, estimate_x): not an Experiment 1 trial to animate")
    extent = search_extent(traj, footprint)
    fig = new_frame_figure()
    ax = fig.add_axes((0.09, 0.1, 0.68, 0.8))
    ax.set_anchor("E")  # next to the colorbar whatever the equal aspect leaves
    cax = fig.add_axes((0.8, 0.1, 0.025, 0.8))
    fig.colorbar(ScalarMappable(Normalize(0.0, 1.0), weight_colormap()), cax=cax,
                 label="particle weight / largest weight [-]")
    steps = frame_steps(len(traj.t), len(traj.clouds.get(PARTICLES_TOPIC) or []))

    def draw(k: int) -> None:
        ax.clear()
        draw_search_view(ax, traj, k, footprint, extent, f"{title}: ")
        ax.legend(loc="upper left", fontsize=6, framealpha=0.6)

    return write_gif(fig, draw, steps, path)
