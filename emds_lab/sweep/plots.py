"""Figures of a sweep report: a box plot per numeric metric, a bar chart of success rates."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure  # no pyplot: no backend or global figure state

from .preset import Reference
from .runs import Run
from .stats import GroupKey, metric_values

#: Units of the shipped tasks' metrics (README, "Units"), for the axis labels.
METRIC_UNITS = {
    "time_to_estimate": "s", "time_to_reach": "s", "time_to_converge": "s", "duration": "s",
    "filter_time_s": "s", "path_length": "m", "final_estimate_error": "m",
    "final_reach_distance": "m", "final_distance": "m", "displacement": "m",
    "max_displacement": "m", "max_force": "N", "n_contacts": "count",
    "n_filter_updates": "count", "n_collisions": "count", "n_samples": "count",
}


def metric_label(metric: str) -> str:
    """``metric [unit]`` for a known metric, else the metric's name."""
    unit = METRIC_UNITS.get(metric)
    return f"{metric} [{unit}]" if unit else metric


def _tick_labels(ax, labels: list[str]) -> None:
    """Group labels under the ticks (the figure is 1.1 in wide per group: no overlap)."""
    ax.set_xticklabels(labels, fontsize=8)


def _labels(groups: dict[GroupKey, list[Run]], keys: list[str]) -> list[str]:
    if not keys:
        return ["all runs"]
    return ["\n".join(f"{k}={v}" for k, v in zip(keys, g)) for g in groups]


def _colors(groups: dict[GroupKey, list[Run]], keys: list[str], contrast: str | None) -> list:
    if contrast not in keys:
        return ["C0"] * len(groups)
    ci = keys.index(contrast)
    values = list(dict.fromkeys(g[ci] for g in groups))
    return [f"C{values.index(g[ci]) % 10}" for g in groups]


def _figure(n: int) -> tuple:
    fig = Figure(figsize=(max(4.0, 1.1 * n + 1.5), 4.2))
    return fig, fig.add_subplot()


def box_plot(groups: dict[GroupKey, list[Run]], keys: list[str], metric: str, path: Path,
             contrast: str | None = None, reference: Reference | None = None) -> Path:
    """Box plot of ``metric`` per group (points on top; reference values as red crosses)."""
    data = [metric_values(runs, metric) for runs in groups.values()]
    fig, ax = _figure(len(data))
    pos = np.arange(1, len(data) + 1)
    nonempty = [i for i, d in enumerate(data) if d.size]
    if nonempty:
        boxes = ax.boxplot([data[i] for i in nonempty], positions=pos[nonempty], widths=0.6,
                           patch_artist=True, showfliers=False)
        for patch, i in zip(boxes["boxes"], nonempty):
            patch.set_facecolor(_colors(groups, keys, contrast)[i])
            patch.set_alpha(0.45)
    for i, d in enumerate(data):  # every run as a point, spread evenly across the box
        offsets = np.linspace(-0.18, 0.18, d.size) if d.size > 1 else np.zeros(d.size)
        ax.plot(pos[i] + offsets, d, "k.", ms=4, alpha=0.7)
    refs = [(pos[i], reference.lookup(dict(zip(keys, g)), metric)) for i, g in enumerate(groups)
            ] if reference is not None else []
    refs = [(x, v) for x, v in refs if v is not None]
    if refs:
        ax.plot(*zip(*refs), "rx", ms=9, mew=2, label=reference.label)
        ax.legend(loc="best", fontsize=8)
    ax.set_xticks(pos)
    _tick_labels(ax, _labels(groups, keys))
    ax.set_xlim(0.4, len(data) + 0.6)
    ax.set_ylabel(metric_label(metric))
    ax.set_title(f"{metric} (n = {', '.join(str(d.size) for d in data)})", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def rate_plot(groups: dict[GroupKey, list[Run]], keys: list[str], metrics: list[str],
              path: Path) -> Path:
    """Bars of the success rate of each bool metric per group, each bar labelled ``k/n``
    (so a rate of 0 is visible); the legend sits above the axes, clear of the bars."""
    fig, ax = _figure(max(len(groups), len(groups) * len(metrics) // 2 + 1))
    width = 0.8 / max(1, len(metrics))
    pos = np.arange(len(groups))
    for j, metric in enumerate(metrics):
        values = [metric_values(runs, metric) for runs in groups.values()]
        rates = [float(np.mean(v)) if v.size else np.nan for v in values]
        bars = ax.bar(pos + (j - (len(metrics) - 1) / 2) * width, rates, width, label=metric,
                      color=f"C{j % 10}")
        ax.bar_label(bars, [f"{int(np.sum(v))}/{v.size}" if v.size else "n/a" for v in values],
                     fontsize=7, padding=1)
    ax.set_xticks(pos)
    _tick_labels(ax, _labels(groups, keys))
    ax.set_ylim(0, 1.12)
    ax.set_ylabel("success rate (true runs / n) [-]")
    ax.set_title("success rates per group", fontsize=10, pad=22)
    ax.legend(fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=len(metrics),
              frameon=False)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


__all__ = ["METRIC_UNITS", "box_plot", "metric_label", "rate_plot"]
