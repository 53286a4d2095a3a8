"""Animated GIFs of a run from its trajectory (``emds-lab-replay RUN --animate FILE.gif``).

A GIF holds between :data:`MIN_FRAMES` and :data:`MAX_FRAMES` frames of
:data:`FRAME_SIZE` pixels, at steps spread evenly over the run (a rollout:
:data:`ROLLOUT_FRAMES`, or one per step of a shorter run); frames are encoded by
pillow through matplotlib's ``PillowWriter`` (no ffmpeg) and kept in memory until the
one file is written. :func:`animate_rollout` is the 2-D view of a kinematic rollout (the
state's path over the modulated field, as in Fig. 1); the tasks' ``animate`` methods pick
their view.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np
from matplotlib.figure import Figure

from emds_lab.ds import EMDS

from .loop import Trajectory

#: Fewest and most frames of an animation.
MIN_FRAMES, MAX_FRAMES = 20, 200
#: Width and height of a frame (pixels).
FRAME_SIZE = (640, 480)
#: Frames per second of the GIF.
FPS = 10
#: Frames of a rollout's animation (10 s), fewer for a run of fewer steps.
ROLLOUT_FRAMES = 100
_DPI = 100


def frame_steps(n_steps: int, wanted: int | None = None) -> np.ndarray:
    """Step indices of the frames: ``wanted`` (default ``n_steps``) clipped to
    [MIN_FRAMES, MAX_FRAMES], spread evenly over the steps (repeated for a short run)."""
    if n_steps < 1:
        raise ValueError("no steps to animate")
    n = int(np.clip(n_steps if wanted is None else wanted, MIN_FRAMES, MAX_FRAMES))
    return np.linspace(0, n_steps - 1, n).round().astype(int)


def gif_path(path: str | Path) -> Path:
    """The GIF to write, checked: a ``.gif`` name in an existing folder (nothing else is
    created)."""
    path = Path(path)
    if path.suffix.lower() != ".gif":
        raise ValueError(f"--animate {path}: expected a file name ending in .gif")
    if not path.parent.is_dir():
        raise ValueError(f"--animate {path}: folder {path.parent} does not exist")
    if path.is_dir():
        raise ValueError(f"--animate {path}: is a folder, expected a .gif file name")
    return path


def new_frame_figure() -> Figure:
    """A figure of :data:`FRAME_SIZE` pixels."""
    return Figure(figsize=(FRAME_SIZE[0] / _DPI, FRAME_SIZE[1] / _DPI), dpi=_DPI)


def write_gif(fig: Figure, draw: Callable[[int], None], steps: np.ndarray,
              path: str | Path) -> Path:
    """Draw ``draw(k)`` for each step index of ``steps`` on ``fig`` and write the GIF.

    Parameters
    ----------
    fig : Figure
        Of :data:`FRAME_SIZE`; ``draw`` updates its artists for step ``k``.
    steps : array of int, shape (n,)
        From :func:`frame_steps`.
    path : Path
        Checked by :func:`gif_path`; the only file written.
    """
    from matplotlib.animation import PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    path = gif_path(path)
    FigureCanvasAgg(fig)
    writer = PillowWriter(fps=FPS)
    with writer.saving(fig, str(path), dpi=_DPI):
        for k in steps:
            draw(int(k))
            writer.grab_frame()
    return path


def freeze(fig: Figure, ax: Any) -> None:
    """Replace what ``ax`` shows now by its picture (one image), so that each frame
    redraws one image instead of every streamline and arrow. Call it once the axes are
    laid out and the legend is made (the legend keeps its own handles)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    legend = ax.get_legend()
    if legend is not None:
        legend.set_visible(False)
    canvas.draw()
    box = ax.bbox
    height = int(canvas.get_width_height()[1])
    rows = slice(height - int(round(box.y1)), height - int(round(box.y0)))
    cols = slice(int(round(box.x0)), int(round(box.x1)))
    picture = np.asarray(canvas.buffer_rgba())[rows, cols].copy()
    for artist in [*ax.images, *ax.collections, *ax.patches]:
        artist.remove()
    xlim, ylim, aspect = ax.get_xlim(), ax.get_ylim(), ax.get_aspect()
    ax.imshow(picture, extent=(*xlim, *ylim), origin="upper", aspect="auto",
              interpolation="nearest", zorder=0)
    ax.set_aspect(aspect)
    ax.set_xlim(xlim)
    ax.set_ylim(ylim)
    if legend is not None:
        legend.set_visible(True)


def animate_rollout(traj: Trajectory, path: str | Path, ds: EMDS | None = None,
                    title: str = "", extent: list[float] | None = None) -> Path:
    """The state's path over the field, growing step by step, with s and h in the title.

    Parameters
    ----------
    traj : Trajectory
        ``x`` of shape (T, d), d >= 2; a 3-D or higher state is shown on (x_1, x_2)
        without the field.
    path : Path
        The GIF (:func:`write_gif`).
    ds : EMDS, optional
        For a 2-D state: the modulation strength ``|M(x, 1) - I|`` as grey shading and the
        field at h = 1 as streamlines behind the path.
    extent : [x0, x1, y0, y1], optional
        Axis limits; default the path and the attractor with a margin.
    """
    from .plotting import ATTRACTOR_STYLE, draw_field, rollout_extent, state_axes

    x = traj.x
    if x.ndim != 2 or x.shape[1] < 2:
        raise ValueError(f"a rollout of dimension {x.shape[1] if x.ndim == 2 else 0} has no "
                         "2-D view to animate")
    extent = rollout_extent(traj) if extent is None else extent
    fig = new_frame_figure()
    ax = fig.add_subplot(1, 1, 1)
    if ds is not None and x.shape[1] == 2:
        draw_field(ax, ds, extent)
    (line,) = ax.plot([], [], color="k", lw=1.2, label="trajectory")
    (now,) = ax.plot([], [], marker="o", color="tab:red", linestyle="none", label="state now")
    (goal,) = ax.plot([], [], **ATTRACTOR_STYLE)
    state_axes(ax, extent)
    fig.tight_layout()
    if ds is not None and x.shape[1] == 2:
        freeze(fig, ax)

    def draw(k: int) -> None:
        line.set_data(x[: k + 1, 0], x[: k + 1, 1])
        now.set_data([x[k, 0]], [x[k, 1]])
        goal.set_data([traj.attractor[k, 0]], [traj.attractor[k, 1]])
        ax.set_title(f"{title}  t = {traj.t[k]:.2f} s, s = {traj.s[k, 0]:.2f}, "
                     f"h = {traj.h[k]:.2f}", fontsize=9)

    return write_gif(fig, draw, frame_steps(len(traj.t), min(len(traj.t), ROLLOUT_FRAMES)), path)

