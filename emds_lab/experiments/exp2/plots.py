"""Plots of Experiment 2, drawn from the Trajectory alone (so ``emds-lab-replay --plot``
redraws them from a log): Fig. 12-like signals over time, and a top view (Fig. 16)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from emds_lab.tasks.loop import Trajectory


def _collision_spans(ax, t: np.ndarray, flag: np.ndarray) -> None:
    on = np.nan_to_num(flag) > 0.5
    starts = np.flatnonzero(on & ~np.r_[False, on[:-1]])
    for k in starts:
        ax.axvline(t[k], color="k", ls=":", lw=0.8)


def plot_time_series(traj: Trajectory, path: Path, title: str = "") -> Path:
    """Top: altitude and progress; bottom: s (time since contact), h_s, collision status."""
    from matplotlib.figure import Figure  # no pyplot: no global backend or figure state

    t, ex = traj.t, traj.extra
    fig = Figure(figsize=(8, 5.5))
    top, bottom = fig.subplots(2, 1, sharex=True)
    top.plot(t, ex.get("altitude", np.full_like(t, np.nan)),
             label="altitude, 0 = start, 1 = z_safe")
    top.plot(t, ex.get("progress", np.full_like(t, np.nan)),
             label="progress along the path, 1 = target")
    top.set_ylabel("altitude, progress [-]")
    top.legend(loc="upper left", fontsize=8)
    top.set_title(title)
    s0 = traj.s[:, 0]
    bottom.plot(t, np.where(s0 < 50, s0, np.nan), label="s: time since contact [s]")
    bottom.plot(t, traj.h, label="$h_s(s)$ [-]")
    bottom.plot(t, np.nan_to_num(ex.get("collision", np.zeros_like(t))),
                label="collision (1 = in contact)", color="r", lw=0.8)
    if traj.s.shape[1] > 1:
        bottom.plot(t, traj.s[:, 1], label="s: contact angle [rad]", lw=0.8)
    for ax in (top, bottom):
        _collision_spans(ax, t, ex.get("collision", np.zeros_like(t)))
    bottom.plot([], [], color="k", ls=":", lw=0.8, label="collision onset")
    bottom.set_xlabel("t [s]")
    bottom.set_ylabel("s [s, rad], $h_s$ [-], collision [0/1]")
    bottom.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def plot_top_view(traj: Trajectory, path: Path, start: np.ndarray, target: np.ndarray,
                  title: str = "") -> Path:
    """Probe path seen from above, coloured by h, with the objects' start and end positions."""
    from matplotlib.figure import Figure  # no pyplot: no global backend or figure state

    fig = Figure(figsize=(7, 5))
    ax = fig.add_subplot()
    sc = ax.scatter(traj.x[:, 1], traj.x[:, 0], c=traj.h, s=3, vmin=0, vmax=1, cmap="coolwarm")
    fig.colorbar(sc, ax=ax, label="$h_s$ [-] (probe path)")
    i = 0
    while f"object{i}_x" in traj.extra:
        ox, oy = traj.extra[f"object{i}_x"], traj.extra[f"object{i}_y"]
        first = i == 0  # one legend entry for all obstacles
        ax.plot(oy, ox, "k-", lw=0.8, label="obstacle motion" if first else None)
        ax.plot(oy[0], ox[0], "ko", mfc="none", ms=12, label="obstacle at start" if first else None)
        ax.plot(oy[-1], ox[-1], "ks", ms=5, label="obstacle at end" if first else None)
        i += 1
    ax.plot(start[1], start[0], "g^", ms=9, label="start")
    ax.plot(target[1], target[0], "r*", ms=12, label="target")
    ax.set_xlabel("y [m]")
    ax.set_ylabel("x [m]")
    ax.set_aspect("equal", adjustable="datalim")  # same scale on both axes, the box filled
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path
