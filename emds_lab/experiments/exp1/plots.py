"""Figures of Experiment 1, drawn from the Trajectory alone (so a replay redraws them).

Fig. 6 is the top view of a trial: the hand's path, the particles coloured by weight
(black to red), the object's outline at its true and at its estimated pose, and the
contacts; :func:`draw_search_view` draws it at one step, for the figure's panels and for
the frames of ``emds-lab-replay --animate``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from emds_lab.tasks.loop import Trajectory, first_time

#: Log topic of the particle cloud (points x, y, z and the weight).
PARTICLES_TOPIC = "/filter/particles"
#: Footprint of the object in its frame when the config does not say: a 4-cm circle.
_DEFAULT_RADIUS = 0.04


def plot_fig7(traj: Trajectory, path: str | Path, title: str = "search_grasp",
              tolerance: float = 0.015) -> Path:
    """Paper Fig. 7: s, h_s(s) and the hand's altitude over time, with the times at which
    the estimate and the hand first came within the tolerance.

    Parameters
    ----------
    traj : Trajectory
        Needs ``s`` (T, 1), ``h`` (T,) and ``extra["altitude"]`` (T,).
    path : Path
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


# --- Fig. 6: the search seen from above ---------------------------------------------------
def _rotation(q_xyzw: Any) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (x, y, z, w)."""
    x, y, z, w = np.asarray(q_xyzw, dtype=float) / np.linalg.norm(q_xyzw)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def primitive_outline(kind: str, dimensions: Any, position: Any = (0.0, 0.0, 0.0),
                      orientation: Any = (0.0, 0.0, 0.0, 1.0), n: int = 32) -> np.ndarray:
    """The outline of one primitive seen from above (its projection on x-y), object frame.

    Parameters
    ----------
    kind : {"cylinder", "sphere", "box"}
    dimensions : tuple of float
        As :class:`~emds_lab.sim.objects.Primitive`: (radius, height), (radius,) or the
        box's full lengths (m).
    position, orientation : the primitive's pose in the object frame (quaternion x, y, z, w)
    n : int
        Points per circle.

    Returns
    -------
    polygon : array, shape (m, 2)
        The convex hull of the projection, counter-clockwise (m).
    """
    from scipy.spatial import ConvexHull

    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    if kind == "sphere":
        (r,) = dimensions
        return np.asarray(position, float)[:2] + r * np.column_stack([np.cos(a), np.sin(a)])
    if kind == "cylinder":
        r, h = dimensions
        ring = np.column_stack([r * np.cos(a), r * np.sin(a), np.zeros(n)])
        local = np.vstack([ring + [0, 0, -h / 2], ring + [0, 0, h / 2]])
    else:
        half = np.asarray(dimensions, float) / 2.0
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        local = local * half
    pts = (local @ _rotation(orientation).T + np.asarray(position, float))[:, :2]
    return pts[ConvexHull(pts).vertices]


def object_footprint(cfg: Any) -> list[np.ndarray]:
    """Outlines (object frame, m) of the first object of a run's config, seen from above.

    Parameters
    ----------
    cfg : DictConfig or None
        The run's config (``plant.world.objects[0]``: a built-in name or a ``spec``).

    Returns
    -------
    list of array, shape (m, 2)
        One polygon per primitive; a 4-cm circle when the config names no object.
    """
    from omegaconf import OmegaConf

    node = OmegaConf.select(cfg, "plant.world.objects.0", default=None) if cfg is not None \
        else None
    if node is None:
        return [primitive_outline("sphere", (_DEFAULT_RADIUS,))]
    from emds_lab.sim.world import ObjectConfig

    entry = OmegaConf.to_container(node, resolve=True)
    spec = ObjectConfig(name=entry.get("name", "cylinder"), spec=entry.get("spec")).object_spec()
    return [primitive_outline(p.kind, p.dimensions, p.position, p.orientation)
            for p in spec.primitives]


def place(polygons: list[np.ndarray], x: float, y: float, yaw: float) -> list[np.ndarray]:
    """Polygons of the object frame placed at the planar pose (x, y, yaw), world frame."""
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    return [poly @ rot.T + [x, y] for poly in polygons]


def cloud_at(traj: Trajectory, t: float) -> np.ndarray | None:
    """The last particle cloud logged at or before ``t`` (the first one before it), (n, 4)."""
    clouds = traj.clouds.get(PARTICLES_TOPIC) or []
    if not clouds:
        return None
    times = np.array([c[0] for c in clouds])
    i = max(int(np.searchsorted(times, t + 1e-9, side="right")) - 1, 0)
    return clouds[i][1]


def search_extent(traj: Trajectory, footprint: list[np.ndarray] | None = None,
                  margin: float = 0.03) -> list[float]:
    """Axis limits [x0, x1, y0, y1] (m) holding the path, the first cloud and the object
    at its true and estimated poses (its outline's reach from its origin, if given)."""
    ex = traj.extra
    pts = [traj.x[:, :2]]
    reach = max((float(np.linalg.norm(p, axis=1).max()) for p in footprint or []), default=0.0)
    for kx, ky in (("object_x", "object_y"), ("estimate_x", "estimate_y")):
        if kx in ex and ky in ex:
            centres = np.column_stack([ex[kx], ex[ky]])
            pts += [centres - reach, centres + reach]
    first = cloud_at(traj, float(traj.t[0]))
    if first is not None:
        pts.append(first[:, :2])
    p = np.vstack(pts)
    p = p[np.isfinite(p).all(axis=1)]
    lo, hi = p.min(axis=0) - margin, p.max(axis=0) + margin
    return [float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])]


def weight_colormap() -> Any:
    """Black (low weight) to red (high weight), the particles' colours in the paper."""
    from matplotlib.colors import LinearSegmentedColormap

    return LinearSegmentedColormap.from_list("particle_weight", ["black", "red"])


def _outline(ax: Any, polygons: list[np.ndarray], x: float, y: float, yaw: float,
             label: str, **style: Any) -> None:
    from matplotlib.patches import Polygon

    for i, poly in enumerate(place(polygons, x, y, yaw)):
        ax.add_patch(Polygon(poly, closed=True, fill=False, label=label if i == 0 else None,
                             **style))
    reach = 0.06  # the object's x axis, as the paper's frames show it
    ax.plot([x, x + reach * np.cos(yaw)], [y, y + reach * np.sin(yaw)],
            color=style.get("edgecolor"), lw=1.0, ls=style.get("linestyle", "-"))


def draw_search_view(ax: Any, traj: Trajectory, k: int, footprint: list[np.ndarray],
                     extent: list[float], title: str = "") -> Any:
    """The top view at step ``k``: path so far, particles, true and estimated outline,
    contacts so far. Returns the particles' scatter (None without a cloud).

    Parameters
    ----------
    ax : matplotlib Axes
    traj : Trajectory
        Uses ``x`` (T, 3) and ``extra`` ``object_*``, ``estimate_*``, ``contact_*`` (the
        poses are left out when absent) and ``clouds["/filter/particles"]``.
    k : int
        Step index.
    footprint : list of array, shape (m, 2)
        The object's outline in its frame (:func:`object_footprint`).
    extent : [x0, x1, y0, y1]
        Axis limits (m).
    """
    ex, t = traj.extra, float(traj.t[k])
    sc = None
    cloud = cloud_at(traj, t)
    if cloud is not None:
        w = cloud[:, 3]
        rel = w / w.max() if w.max() > 0 else np.zeros_like(w)
        order = np.argsort(rel, kind="stable")  # heavy particles drawn on top
        sc = ax.scatter(cloud[order, 0], cloud[order, 1], c=rel[order], cmap=weight_colormap(),
                        vmin=0.0, vmax=1.0, s=7, linewidths=0, label="particles (colour: weight)")
    if "object_x" in ex:
        _outline(ax, footprint, ex["object_x"][k], ex["object_y"][k], ex["object_yaw"][k],
                 "object, true pose", edgecolor="tab:blue", linewidth=1.8)
    if "estimate_x" in ex:
        _outline(ax, footprint, ex["estimate_x"][k], ex["estimate_y"][k], ex["estimate_yaw"][k],
                 "object, estimated pose (filter mean)", edgecolor="tab:orange", linewidth=1.4,
                 linestyle="--")
    ax.plot(traj.x[: k + 1, 0], traj.x[: k + 1, 1], color="tab:green", lw=1.3,
            label="hand path (grasp point)")
    ax.plot(*traj.x[0, :2], marker="^", color="tab:green", linestyle="none", label="start")
    ax.plot(*traj.x[k, :2], marker="o", mfc="none", mec="tab:green", mew=1.5,
            linestyle="none", label="hand now")
    if "contact_x" in ex:
        cx, cy = ex["contact_x"][: k + 1], ex["contact_y"][: k + 1]
        seen = np.isfinite(cx) & np.isfinite(cy)
        ax.plot(cx[seen], cy[seen], marker="x", color="tab:purple", linestyle="none", ms=5,
                label="contacts")
    ax.set_xlim(extent[:2])
    ax.set_ylim(extent[2:])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    h = f", h = {traj.h[k]:.2f}" if np.isfinite(traj.h[k]) else ""
    ax.set_title(f"{title}t = {t:.1f} s{h}", fontsize=9)
    return sc


def fig6_instants(traj: Trajectory, n: int = 4) -> list[int]:
    """Step indices of the panels: the start, the first contact, the switch to the grasp
    (h first >= 0.5) and the end; evenly spaced steps fill in for the events that did not
    happen. Sorted, ``min(n, T)`` distinct indices."""
    T = len(traj.t)
    events = [0, T - 1]
    contact = traj.extra.get("contact_x")
    if contact is not None and np.isfinite(contact).any():
        events.append(int(np.flatnonzero(np.isfinite(contact))[0]))
    if np.any(traj.h >= 0.5):
        events.append(int(np.flatnonzero(traj.h >= 0.5)[0]))
    chosen = sorted(set(events))[:n]
    for k in np.linspace(0, T - 1, n + 2).round().astype(int)[1:-1]:
        if len(chosen) >= min(n, T):
            break
        if int(k) not in chosen:
            chosen = sorted({*chosen, int(k)})
    return chosen[:n]


def plot_fig6(traj: Trajectory, path: str | Path, footprint: list[np.ndarray],
              title: str = "search_grasp") -> Path:
    """Paper Fig. 6: the trial seen from above at four instants (:func:`fig6_instants`).

    Parameters
    ----------
    traj : Trajectory
        See :func:`draw_search_view`.
    path : Path
        The PNG to write.
    footprint : list of array, shape (m, 2)
        :func:`object_footprint`.
    """
    from matplotlib.figure import Figure

    path = Path(path)
    extent = search_extent(traj, footprint)
    fig = Figure(figsize=(9.0, 8.8), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    mappable = None
    instants = fig6_instants(traj, len(axes))
    for i, (ax, k) in enumerate(zip(axes, instants)):
        sc = draw_search_view(ax, traj, k, footprint, extent, f"({'abcd'[i]}) ")
        mappable = mappable or sc
    for ax in axes[len(instants):]:
        ax.set_visible(False)
    handles, labels = axes[0].get_legend_handles_labels()
    axes[0].legend(handles, labels, loc="best", fontsize=7, framealpha=0.8)
    if mappable is not None:
        fig.colorbar(mappable, ax=list(axes), shrink=0.6,
                     label="particle weight / largest weight [-]")
    fig.suptitle(f"{title}: the search seen from above (cf. paper Fig. 6)", fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    return path
