"""Plots of learned models: 2-D fields with demonstrations, and h_s with its GP band.

Functions take a matplotlib ``Axes`` and return it; they never create figures or call
pyplot, so they work with any backend (use ``MPLBACKEND=Agg`` headless).
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

from .demonstrations import Demonstration
from .metrics import reproduce as reproduce_demos

__all__ = ["plot_learned_field", "plot_activation"]


def _field(model: Any) -> Callable[[np.ndarray], np.ndarray]:
    if hasattr(model, "predict"):
        return model.predict
    if callable(model):
        return model
    raise TypeError(f"cannot plot a {type(model).__name__}: need predict(X) or a callable")


def plot_learned_field(
    ax,
    model: Any,
    demos: Sequence[Demonstration] = (),
    bounds: tuple[float, float, float, float] | None = None,
    resolution: int = 40,
    reproduce: bool = True,
    show_support: bool = True,
    title: str | None = None,
):
    """Streamlines of a learned 2-D field, the demonstrations and their reproductions.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    model : object with ``predict(X)`` ((n, 2) -> (n, 2)) or such a callable
        A learned OD, a :class:`.GPMDS` (its support points are drawn), ...
    demos : sequence of Demonstration
        Drawn as solid lines; with ``reproduce`` the model is rolled out (dashed) from
        each start for as long as the demonstration lasts.
    bounds : (xmin, xmax, ymin, ymax), optional
        Default: the demonstrations' extent plus 15 %.
    resolution : int
        Grid points per axis for the streamlines.

    Returns
    -------
    ax
    """
    f = _field(model)
    if bounds is None:
        pts = np.concatenate([d.pos for d in demos]) if demos else np.array([[-1.0, -1.0],
                                                                              [1.0, 1.0]])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = 0.15 * np.maximum(hi - lo, 1e-3)
        bounds = (lo[0] - pad[0], hi[0] + pad[0], lo[1] - pad[1], hi[1] + pad[1])
    xs = np.linspace(bounds[0], bounds[1], resolution)
    ys = np.linspace(bounds[2], bounds[3], resolution)
    gx, gy = np.meshgrid(xs, ys)
    V = f(np.column_stack([gx.ravel(), gy.ravel()]))
    speed = np.linalg.norm(V, axis=1).reshape(gx.shape)
    ax.streamplot(gx, gy, V[:, 0].reshape(gx.shape), V[:, 1].reshape(gx.shape),
                  color=speed, cmap="Greys", density=1.2, linewidth=0.7, arrowsize=0.7)
    for i, d in enumerate(demos):
        ax.plot(d.pos[:, 0], d.pos[:, 1], color="tab:red", lw=1.5,
                label="demonstrations" if i == 0 else None)
    if reproduce and demos:
        for i, traj in enumerate(reproduce_demos(f, demos)):
            ax.plot(traj[:, 0], traj[:, 1], color="tab:green", lw=1.2, ls="--",
                    label="reproductions" if i == 0 else None)
    if show_support and hasattr(model, "support_") and hasattr(model, "n_support_"):
        sup = np.asarray(model.support_)
        if getattr(model, "relative_to_attractor", False):
            sup = sup + model.od.attractor
        if sup.size:
            ax.scatter(sup[:, 0], sup[:, 1], s=6, color="tab:blue", zorder=3,
                       label=f"GP support ({sup.shape[0]})")
    attractor = getattr(model, "attractor", None)
    if attractor is None and hasattr(model, "od"):
        attractor = model.od.attractor
    if attractor is not None:
        ax.plot(attractor[0], attractor[1], marker="*", ms=12, color="k", ls="none",
                label="attractor")
    ax.set_xlim(bounds[0], bounds[1])
    ax.set_ylim(bounds[2], bounds[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x0")
    ax.set_ylabel("x1")
    if title:
        ax.set_title(title)
    ax.legend(loc="best", fontsize=7)
    return ax


def plot_activation(
    ax,
    model: Any,
    samples: tuple[np.ndarray, np.ndarray] | None = None,
    s_range: Sequence[float] | None = None,
    resolution: int = 200,
    xlabel: str = "s",
):
    """The learned h_s(s): GP mean, a +-2 std band (1-D), and the training samples.

    For a 1-D signal: the GP mean, the ``mean +- 2 std`` band (as the paper's Fig. 4 and
    Fig. 9) and h_s itself (the mean clipped to [0, 1]). For a 2-D signal: h_s as a colour
    map, the std as contour lines, and the samples coloured by their h (as Fig. 15).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    model : GPActivation (needs ``predict(S, return_std=True)``) or any activation
    samples : (S (n,) or (n, m), H (n,)), optional
    s_range : (lo, hi) for 1-D, or (lo0, hi0, lo1, hi1) for 2-D; default from the samples

    Returns
    -------
    ax
    """
    S = H = None
    if samples is not None:
        S = np.asarray(samples[0], dtype=float)
        S = S[:, None] if S.ndim == 1 else S
        H = np.asarray(samples[1], dtype=float)
    dim = int(getattr(model, "input_dim", 1 if S is None else S.shape[1]))
    has_std = hasattr(model, "predict")

    def limits(j):
        if S is None:
            return 0.0, 1.0
        lo, hi = S[:, j].min(), S[:, j].max()
        pad = 0.1 * max(hi - lo, 1e-3)
        return lo - pad, hi + pad

    if dim == 1:
        lo, hi = (s_range if s_range is not None else limits(0))
        grid = np.linspace(lo, hi, resolution)[:, None]
        if has_std:
            mean, std = model.predict(grid, return_std=True)
            ax.fill_between(grid[:, 0], mean - 2 * std, mean + 2 * std, color="tab:blue",
                            alpha=0.25, label="GP mean +- 2 std")
            ax.plot(grid[:, 0], mean, color="tab:blue", lw=1, ls=":", label="GP mean")
        ax.plot(grid[:, 0], np.asarray(model(grid)), color="tab:blue", lw=2, label="h_s(s)")
        if S is not None:
            ax.scatter(S[:, 0], H, s=8, color="k", zorder=3, label="samples")
        ax.set_xlim(lo, hi)
        ax.set_ylim(-0.25, 1.25)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("h_s")
        ax.legend(loc="best", fontsize=7)
        return ax
    if dim != 2:
        raise ValueError(f"plot_activation draws 1-D or 2-D signals, got input_dim {dim}")
    if s_range is not None:
        (lo0, hi0), (lo1, hi1) = (s_range[0], s_range[1]), (s_range[2], s_range[3])
    else:
        (lo0, hi0), (lo1, hi1) = limits(0), limits(1)
    n = int(np.sqrt(resolution * 20))
    g0, g1 = np.meshgrid(np.linspace(lo0, hi0, n), np.linspace(lo1, hi1, n))
    grid = np.column_stack([g0.ravel(), g1.ravel()])
    h = np.asarray(model(grid)).reshape(g0.shape)
    mesh = ax.pcolormesh(g0, g1, h, cmap="viridis", vmin=0, vmax=1, shading="auto")
    ax.figure.colorbar(mesh, ax=ax, label="h_s")
    if has_std:
        _, std = model.predict(grid, return_std=True)
        cs = ax.contour(g0, g1, std.reshape(g0.shape), colors="w", linewidths=0.6)
        ax.clabel(cs, fontsize=6)
    if S is not None:
        ax.scatter(S[:, 0], S[:, 1], c=H, cmap="viridis", vmin=0, vmax=1, s=10,
                   edgecolors="k", linewidths=0.3)
    ax.set_xlabel(f"{xlabel}0")
    ax.set_ylabel(f"{xlabel}1")
    return ax
