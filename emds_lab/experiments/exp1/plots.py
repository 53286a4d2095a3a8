"""Figures of Experiment 1, drawn from the Trajectory alone (so a replay redraws them)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from emds_lab.tasks.loop import Trajectory, first_time


def plot_fig7(traj: Trajectory, path: str | Path, title: str = "search_grasp") -> Path:
    """Paper Fig. 7: s, h_s(s) and the hand's altitude over time, with the times at which
    the estimate and the hand first came within the tolerance.

    Parameters
    ----------
    traj : Trajectory
        Needs ``s`` (T, 1), ``h`` (T,) and ``extra["altitude"]`` (T,).
    path : path
        The PNG to write.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    fig, axes = plt.subplots(3, 1, figsize=(6.5, 6.0), sharex=True)
    axes[0].plot(traj.t, traj.s[:, 0], color="tab:blue")
    axes[0].set_ylabel("s (PF uncertainty)")
    axes[1].plot(traj.t, traj.h, color="tab:orange")
    axes[1].set_ylabel("h_s(s)")
    axes[1].set_ylim(-0.05, 1.05)
    axes[2].plot(traj.t, 100.0 * traj.extra["altitude"], color="tab:green")
    axes[2].set_ylabel("altitude (cm)")
    axes[2].set_xlabel("t (s)")
    reach_key = "reach_distance_3d" if "reach_distance_3d" in traj.extra else "reach_distance"
    marks = (("estimate_error", "estimated", "tab:purple"), (reach_key, "reached", "k"))
    for key, label, color in marks:
        if key in traj.extra:
            t_mark = first_time(traj.t, traj.extra[key] <= 0.015)
            if t_mark is not None:
                for ax in axes:
                    ax.axvline(t_mark, color=color, ls="--", lw=0.8)
                axes[0].text(t_mark, float(np.nanmax(traj.s[:, 0])), f" {label}",
                             color=color, va="top", fontsize=8)
    axes[0].set_title(f"{title}: signal, activation and altitude (cf. paper Fig. 7)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
