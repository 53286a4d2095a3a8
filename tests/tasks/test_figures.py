"""Figures a person can read: axis labels with units, legends, a colorbar where colour is s
or h, no overlapping labels, a 3-D figure for a 3-D rollout; and no module sets
matplotlib's global backend (every figure is a ``matplotlib.figure.Figure``, no pyplot).

Each figure function is called on a small synthetic trajectory; ``Figure.savefig`` is
wrapped to keep the figure, which is then drawn and inspected.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from emds_lab.experiments.exp1.plots import plot_fig7
from emds_lab.experiments.exp2.plots import plot_time_series, plot_top_view
from emds_lab.paths import CONF_DIR
from emds_lab.sweep.plots import box_plot, rate_plot
from emds_lab.sweep.runs import Run
from emds_lab.tasks.base import build_ds
from emds_lab.tasks.loop import Trajectory
from emds_lab.tasks.plotting import plot_rollout_2d, plot_rollout_3d
from emds_lab.tasks.runner import run_task

PACKAGE = Path(__file__).resolve().parents[2] / "emds_lab"
UNIT = re.compile(r"\[[^\]]+\]")  # "t [s]", "altitude [cm]", "x_1 [-]"


@pytest.fixture
def saved(monkeypatch):
    """The figures saved during the test."""
    figures: list[Figure] = []
    real = Figure.savefig

    def savefig(self, *args, **kwargs):
        figures.append(self)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return figures


def trajectory(d: int, n: int = 200) -> Trajectory:
    t = np.linspace(0.0, 20.0, n)
    x = np.column_stack([np.cos(t / 5 + k) * np.exp(-t / 10) for k in range(d)])
    s = np.clip(t / 10, 0, 1)[:, None]
    close = np.clip(0.05 - t / 200, 0, None)  # within 1.5 cm from t = 7 s on
    extra = {"altitude": 0.2 - 0.01 * t, "estimate_error": close, "reach_distance": close + 1e-3,
             "progress": t / 20, "collision": (np.abs(t - 8) < 1).astype(float),
             "object0_x": 0.55 + 0 * t, "object0_y": 0.01 * t}
    return Trajectory(t=t, x=x, xdot=np.gradient(x, axis=0), xdot_des=np.gradient(x, axis=0),
                      s=s, h=1 - s[:, 0], attractor=np.zeros((n, d)), extra=extra)


def plot_axes(fig: Figure) -> list:
    """The plotting axes of a figure (colorbars excluded)."""
    colorbars = {a for a in fig.axes if a.get_label() == "<colorbar>"}
    return [a for a in fig.axes if a not in colorbars]


def numeric_ticks(labels) -> bool:
    """False for a categorical axis (group names under the ticks: no unit to give)."""
    texts = [t.get_text().replace("\u2212", "-") for t in labels if t.get_text()]
    try:
        [float(t) for t in texts]
    except ValueError:
        return False
    return True


def assert_readable(fig: Figure, colorbar: bool) -> None:
    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)
    axes = plot_axes(fig)
    for ax in axes:
        xlabel = ax.get_xlabel()
        if not xlabel:  # a shared time axis is labelled once, under the lowest plot
            xlabel = " ".join(o.get_xlabel() for o in axes
                              if o is not ax and ax.get_shared_x_axes().joined(ax, o))
        labels = [ax.get_ylabel()] + ([xlabel] if numeric_ticks(ax.get_xticklabels()) else [])
        if hasattr(ax, "get_zlabel"):
            labels.append(ax.get_zlabel())
        for label in labels:
            assert UNIT.search(label), f"axis label without a unit: {label!r}"
        assert ax.get_legend() is not None, f"no legend on axes {labels}"
        ticks = [t.get_window_extent(renderer) for t in ax.get_xticklabels()
                 if t.get_visible() and t.get_text()]
        for a, b in zip(ticks, ticks[1:]):
            assert not a.overlaps(b), "x tick labels overlap"
        texts = [t.get_window_extent(renderer) for t in ax.texts if t.get_text()]
        for i, a in enumerate(texts):
            assert not any(a.overlaps(b) for b in texts[i + 1:]), "text labels overlap"
    has_colorbar = any(a.get_label() == "<colorbar>" for a in fig.axes)
    assert has_colorbar == colorbar
    for cb in (a for a in fig.axes if a.get_label() == "<colorbar>"):
        assert re.search(r"\b[sh]|h_s", cb.get_ylabel()), cb.get_ylabel()


def test_no_module_sets_the_global_backend_or_uses_pyplot():
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names]
                module = getattr(node, "module", None) or ""
                assert "matplotlib.pyplot" not in names and module != "matplotlib.pyplot" and \
                    not (module == "matplotlib" and "pyplot" in names), f"{path}: pyplot"
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
                assert not (node.func.attr == "use" and isinstance(node.func.value, ast.Name)
                            and node.func.value.id in ("matplotlib", "mpl")), \
                    f"{path}:{node.lineno}: sets matplotlib's backend"


def test_rollout_figures(saved, tmp_path):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["task=fig1a"])
    plot_rollout_2d(trajectory(2), build_ds(cfg), tmp_path / "a.png", "fig1a")
    assert_readable(saved[-1], colorbar=True)
    legend = [t.get_text() for t in plot_axes(saved[-1])[0].get_legend().get_texts()]
    assert any("locality" in t for t in legend), legend  # the grey shading is named
    plot_rollout_3d(trajectory(3), tmp_path / "b.png", "3-D")
    assert_readable(saved[-1], colorbar=True)
    assert plot_axes(saved[-1])[0].name == "3d"


def test_a_3d_rollout_writes_a_3d_figure(saved, tmp_path):
    overrides = ["task=rollout", "task.x0=[0.8,0.6,0.5]", "od.attractor=[0,0,0]", "od.A=2",
                 "modulation.dim=3", "modulation.axis=[0,0,1]", "signal=ramp",
                 "task.duration=2.0"]
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    run_task(cfg, tmp_path)
    assert (tmp_path / "rollout.png").stat().st_size > 10_000
    assert plot_axes(saved[-1])[0].name == "3d"


def test_experiment_figures(saved, tmp_path):
    plot_fig7(trajectory(3), tmp_path / "fig7.png")
    assert_readable(saved[-1], colorbar=False)
    assert not any(ax.texts for ax in plot_axes(saved[-1]))  # marks named in the legends
    legend = [t.get_text() for t in plot_axes(saved[-1])[0].get_legend().get_texts()]
    assert any(t.startswith("estimated") for t in legend)
    assert any(t.startswith("reached") for t in legend)
    plot_time_series(trajectory(3), tmp_path / "ts.png")
    assert_readable(saved[-1], colorbar=False)
    plot_top_view(trajectory(3), tmp_path / "top.png", np.array([0.55, -0.3, 0.3]),
                  np.array([0.55, 0.3, 0.3]))
    assert_readable(saved[-1], colorbar=True)


def test_report_figures(saved, tmp_path):
    groups = {}
    rng = np.random.default_rng(0)
    for obj in ("cylinder", "cross", "drill", "box"):
        for cond in ("emds", "lmds"):
            groups[(obj, cond)] = [
                Run(tmp_path, {"object": obj, "condition": cond}, "completed",
                    {"grasped": bool(rng.random() < 0.5), "time_to_reach": float(rng.random())})
                for _ in range(5)]
    rate_plot(groups, ["object", "condition"], ["grasped"], tmp_path / "rates.png")
    assert_readable(saved[-1], colorbar=False)
    counts = [t.get_text() for t in plot_axes(saved[-1])[0].texts]
    assert len(counts) == 8 and all(re.fullmatch(r"\d/5", c) for c in counts), counts
    box_plot(groups, ["object", "condition"], "time_to_reach", tmp_path / "box.png",
             contrast="condition")
    fig = saved[-1]
    assert plot_axes(fig)[0].get_ylabel() == "time_to_reach [s]"
