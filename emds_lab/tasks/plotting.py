"""Figures drawn by tasks (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from emds_lab.ds import EMDS  # noqa: E402

from .loop import Trajectory  # noqa: E402


def locality_image(ds: EMDS, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """How strongly the modulation acts at h = 1: ``|M - I|`` normalised to [0, 1], (ny, nx)."""
    X, Y = np.meshgrid(xs, ys)
    P = np.c_[X.ravel(), Y.ravel()]
    M = ds.modulation.matrix(P, 1.0, ds.attractor)
    dev = np.linalg.norm(M - np.eye(2), axis=(1, 2)).reshape(X.shape)
    return dev / dev.max() if dev.max() > 0 else dev


def plot_rollout_2d(traj: Trajectory, ds: EMDS, path: Path, title: str = "",
                    extent: list[float] | None = None) -> Path:
    """The paper's Fig. 1 layout: field and trajectory coloured by s, s(t) and h_s(s(t)) below.

    The grey background is the modulation strength |M(x, 1) - I| (the locality l(x));
    streamlines show the modulated field at h = 1 (faint) and the arrows along the
    trajectory the actual velocity, coloured by s.
    """
    if extent is None:
        lo = np.minimum(traj.x.min(axis=0), traj.attractor.min(axis=0))
        hi = np.maximum(traj.x.max(axis=0), traj.attractor.max(axis=0))
        pad = 0.15 * np.max(hi - lo) + 1e-9
        extent = [lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad]
    xs = np.linspace(extent[0], extent[1], 120)
    ys = np.linspace(extent[2], extent[3], 120)
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(5.5, 7.5), gridspec_kw={"height_ratios": [3, 1]})
    ax.imshow(locality_image(ds, xs, ys), extent=extent, origin="lower", cmap="Greys",
              alpha=0.5, vmin=0, vmax=1.5, aspect="auto")
    X, Y = np.meshgrid(xs[::6], ys[::6])
    V = ds.velocity_at_h(np.c_[X.ravel(), Y.ravel()], 1.0)
    ax.streamplot(X, Y, V[:, 0].reshape(X.shape), V[:, 1].reshape(X.shape), color="0.6",
                  density=0.8, linewidth=0.6, arrowsize=0.6)
    s = traj.s[:, 0]
    ax.plot(traj.x[:, 0], traj.x[:, 1], color="k", linewidth=1.0)
    # arrows at equal arc-length spacing; length proportional to speed (longest = 8 % of
    # the plot width) so that a speed scaling is visible
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(traj.x, axis=0), axis=1))]
    idx = np.unique(np.searchsorted(arc, np.linspace(0.0, arc[-1], 45)[:-1]))
    V = traj.xdot_des[idx]
    scale = 0.08 * (extent[1] - extent[0]) / max(np.linalg.norm(V, axis=1).max(), 1e-12)
    q = ax.quiver(traj.x[idx, 0], traj.x[idx, 1], V[:, 0] * scale, V[:, 1] * scale, s[idx],
                  cmap="coolwarm", clim=(0, 1), angles="xy", scale_units="xy", scale=1.0,
                  pivot="tail", width=0.006)
    ax.plot(*traj.attractor[-1, :2], marker="*", color="gold", markersize=14, markeredgecolor="k")
    ax.set_xlim(extent[:2])
    ax.set_ylim(extent[2:])
    ax.set_aspect("equal")
    ax.set_title(title)
    fig.colorbar(q, ax=ax, label="s", shrink=0.8)
    ax2.plot(traj.t, s, label="s")
    ax2.plot(traj.t, traj.h, label="$h_s(s)$")
    ax2.set_xlabel("t [s]")
    ax2.set_ylim(-0.05, 1.05)
    ax2.legend(loc="best")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
