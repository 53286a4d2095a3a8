"""Figures of a sweep report: a box plot per numeric metric, a bar chart of success rates."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure  # no pyplot: no backend or global figure state

from .preset import Reference
from .runs import Run
from .stats import GroupKey, metric_values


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
    ax.set_xticklabels(_labels(groups, keys), fontsize=8)
    ax.set_xlim(0.4, len(data) + 0.6)
    ax.set_ylabel(metric)
    ax.set_title(f"{metric} (n = {', '.join(str(d.size) for d in data)})", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def rate_plot(groups: dict[GroupKey, list[Run]], keys: list[str], metrics: list[str],
              path: Path) -> Path:
    """Bars of the success rate of each bool metric per group."""
    fig, ax = _figure(len(groups) * max(1, len(metrics)) // 2 + 1)
    width = 0.8 / max(1, len(metrics))
    pos = np.arange(len(groups))
    for j, metric in enumerate(metrics):
        rates = [float(np.mean(v)) if (v := metric_values(runs, metric)).size else np.nan
                 for runs in groups.values()]
        ax.bar(pos + (j - (len(metrics) - 1) / 2) * width, rates, width, label=metric,
               color=f"C{j % 10}")
    ax.set_xticks(pos)
    ax.set_xticklabels(_labels(groups, keys), fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("rate (true / n)")
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


__all__ = ["box_plot", "rate_plot"]
