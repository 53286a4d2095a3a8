"""Figures of the kinematic rollouts (Fig. 1 in 2-D, a 3-D view otherwise).

Drawn on :class:`matplotlib.figure.Figure` directly: no pyplot, so no global backend or
figure state is touched (the PNG is rendered by Agg whatever ``MPLBACKEND`` says).
The kinematic examples have no physical units: states are dimensionless ([-]).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from emds_lab.ds import EMDS

from .loop import Trajectory

#: How the attractor is drawn in the 2-D state plots.
ATTRACTOR_STYLE = dict(marker="*", color="gold", markersize=14, markeredgecolor="k",
                       linestyle="none", label="attractor")


def state_axes(ax, extent) -> None:
    """Limits, equal aspect, labels and legend of a 2-D state plot over ``extent``
    (x_min, x_max, y_min, y_max)."""
    ax.set_xlim(extent[:2])
    ax.set_ylim(extent[2:])
    ax.set_aspect("equal")
    ax.set_xlabel("$x_1$ [-]")
    ax.set_ylabel("$x_2$ [-]")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)


def locality_image(ds: EMDS, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """How strongly the modulation acts at h = 1: ``|M - I|`` normalised to [0, 1], (ny, nx)."""
    X, Y = np.meshgrid(xs, ys)
    P = np.c_[X.ravel(), Y.ravel()]
    M = ds.modulation.matrix(P, 1.0, ds.attractor)
    dev = np.linalg.norm(M - np.eye(2), axis=(1, 2)).reshape(X.shape)
    return dev / dev.max() if dev.max() > 0 else dev


def rollout_extent(traj: Trajectory) -> list[float]:
    """Axis limits [x0, x1, y0, y1] holding the path and the attractor, with a 15 % margin."""
    lo = np.minimum(traj.x[:, :2].min(axis=0), traj.attractor[:, :2].min(axis=0))
    hi = np.maximum(traj.x[:, :2].max(axis=0), traj.attractor[:, :2].max(axis=0))
    pad = 0.15 * np.max(hi - lo) + 1e-9
    return [lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad]


def draw_field(ax, ds: EMDS, extent: list[float]) -> None:
    """The background of Fig. 1: the modulation strength ``|M(x, 1) - I|`` as grey shading and
    streamlines of the field at h = 1, both named in the legend."""
    xs = np.linspace(extent[0], extent[1], 120)
    ys = np.linspace(extent[2], extent[3], 120)
    ax.imshow(locality_image(ds, xs, ys), extent=extent, origin="lower", cmap="Greys",
              alpha=0.5, vmin=0, vmax=1.5, aspect="auto")
    ax.fill_between([], [], color="0.55", alpha=0.5,
                    label="modulation strength $|M(x, 1) - I|$ (locality)")
    X, Y = np.meshgrid(xs[::6], ys[::6])
    V = ds.velocity_at_h(np.c_[X.ravel(), Y.ravel()], 1.0)
    ax.streamplot(X, Y, V[:, 0].reshape(X.shape), V[:, 1].reshape(X.shape), color="0.6",
                  density=0.8, linewidth=0.6, arrowsize=0.6)
    ax.plot([], [], color="0.6", linewidth=0.6, label="field at h = 1")


def plot_rollout_2d(traj: Trajectory, ds: EMDS, path: Path, title: str = "",
                    extent: list[float] | None = None) -> Path:
    """The paper's Fig. 1 layout: field and trajectory coloured by s, s(t) and h_s(s(t)) below.

    The grey background is the modulation strength ``|M(x, 1) - I|`` (the locality l(x));
    streamlines show the modulated field at h = 1 (faint) and the arrows along the
    trajectory the actual velocity, coloured by s.
    """
    if extent is None:
        extent = rollout_extent(traj)
    fig = Figure(figsize=(5.8, 7.8))
    ax, ax2 = fig.subplots(2, 1, gridspec_kw={"height_ratios": [3, 1]})
    draw_field(ax, ds, extent)
    s = traj.s[:, 0]
    ax.plot(traj.x[:, 0], traj.x[:, 1], color="k", linewidth=1.0, label="trajectory")
    # arrows at equal arc-length spacing; length proportional to speed (longest = 8 % of
    # the plot width) so that a speed scaling is visible
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(traj.x, axis=0), axis=1))]
    idx = np.unique(np.searchsorted(arc, np.linspace(0.0, arc[-1], 45)[:-1]))
    V = traj.xdot_des[idx]
    scale = 0.08 * (extent[1] - extent[0]) / max(np.linalg.norm(V, axis=1).max(), 1e-12)
    q = ax.quiver(traj.x[idx, 0], traj.x[idx, 1], V[:, 0] * scale, V[:, 1] * scale, s[idx],
                  cmap="coolwarm", clim=(0, 1), angles="xy", scale_units="xy", scale=1.0,
                  pivot="tail", width=0.006)
    ax.plot(*traj.attractor[-1, :2], **ATTRACTOR_STYLE)
    state_axes(ax, extent)
    ax.set_title(title)
    fig.colorbar(q, ax=ax, label="s [-] (arrows: velocity)", shrink=0.8)
    _signal_axes(ax2, traj)
    return _save(fig, path)


def plot_rollout_3d(traj: Trajectory, path: Path, title: str = "") -> Path:
    """A 3-D rollout: the path coloured by s with start and attractor, s(t) and h_s below."""
    fig = Figure(figsize=(6.0, 7.8))
    ax = fig.add_subplot(3, 1, (1, 2), projection="3d")
    x, s = traj.x, traj.s[:, 0]
    ax.plot(x[:, 0], x[:, 1], x[:, 2], color="k", linewidth=0.8, label="trajectory")
    sc = ax.scatter(x[:, 0], x[:, 1], x[:, 2], c=s, cmap="coolwarm", vmin=0, vmax=1, s=6)
    ax.scatter(*x[0], marker="^", color="g", s=50, label="start")
    ax.scatter(*traj.attractor[-1, :3], marker="*", color="gold", edgecolor="k", s=160,
               label="attractor")
    ax.set_xlabel("$x_1$ [-]")
    ax.set_ylabel("$x_2$ [-]")
    ax.set_zlabel("$x_3$ [-]")
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # few ticks: no overlapping tick labels
        axis.set_major_locator(MaxNLocator(4))
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=7)
    fig.colorbar(sc, ax=ax, label="s [-]", shrink=0.7, pad=0.12)
    _signal_axes(fig.add_subplot(3, 1, 3), traj)
    return _save(fig, path)


def _signal_axes(ax, traj: Trajectory) -> None:
    ax.plot(traj.t, traj.s[:, 0], label="s")
    ax.plot(traj.t, traj.h, label="$h_s(s)$")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("s, $h_s$ [-]")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(loc="best", fontsize=8)


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path
