"""Figures of Experiment 1, drawn from the Trajectory alone (so a replay redraws them)."""

from __future__ import annotations

from pathlib import Path

from emds_lab.tasks.loop import Trajectory, first_time


def plot_fig7(traj: Trajectory, path: str | Path, title: str = "search_grasp",
              tolerance: float = 0.015) -> Path:
    """Paper Fig. 7: s, h_s(s) and the hand's altitude over time, with the times at which
    the estimate and the hand first came within the tolerance.

    Parameters
    ----------
    traj : Trajectory
        Needs ``s`` (T, 1), ``h`` (T,) and ``extra["altitude"]`` (T,).
    path : path
        The PNG to write.
    tolerance : float
        Distance (m) at which the estimate and the hand count as arrived.
    """
    from matplotlib.figure import Figure  # no pyplot: no global backend or figure state

    path = Path(path)
    fig = Figure(figsize=(6.5, 6.4))
    axes = fig.subplots(3, 1, sharex=True)
    axes[0].plot(traj.t, traj.s[:, 0], color="tab:blue", label="s: PF position uncertainty")
    axes[0].set_ylabel("s [-]")
    axes[1].plot(traj.t, traj.h, color="tab:orange", label="$h_s(s)$")
    axes[1].set_ylabel("$h_s$ [-]")
    axes[1].set_ylim(-0.05, 1.05)
    axes[2].plot(traj.t, 100.0 * traj.extra["altitude"], color="tab:green",
                 label="grasp point above the table")
    axes[2].set_ylabel("altitude [cm]")
    axes[2].set_xlabel("t [s]")
    # the first times within tolerance: vertical lines named in the legends (no text
    # annotations, which overlap when the two times are close)
    reach_key = "reach_distance_3d" if "reach_distance_3d" in traj.extra else "reach_distance"
    marks = (("estimate_error", "estimated", "tab:purple"), (reach_key, "reached", "k"))
    for key, label, color in marks:
        if key in traj.extra:
            t_mark = first_time(traj.t, traj.extra[key] <= tolerance)
            if t_mark is not None:
                for ax in axes:
                    ax.axvline(t_mark, color=color, ls="--", lw=0.8,
                               label=f"{label} (within {100 * tolerance:g} cm) at {t_mark:.1f} s")
    for ax in axes:
        ax.legend(loc="best", fontsize=7, framealpha=0.8)
    axes[0].set_title(f"{title}: signal, activation and altitude (cf. paper Fig. 7)", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path
