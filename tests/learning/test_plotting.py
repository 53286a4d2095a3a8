import subprocess
import sys

import numpy as np
from matplotlib.collections import PolyCollection, QuadMesh
from matplotlib.figure import Figure

from emds_lab.ds import ConstantActivation, LinearDS
from emds_lab.learning import (
    GPMDS,
    fit_activation_from_samples,
    plot_activation,
    plot_learned_field,
    stack_demonstrations,
)


def test_field_plot_draws_demos_reproductions_support_and_attractor(split_demos):
    train = split_demos[0][:3]
    X, Xdot, groups = stack_demonstrations(train)
    model = GPMDS(LinearDS(np.eye(2), np.zeros(2)), length_scale=0.3).fit(X, Xdot, groups)
    ax = Figure().subplots()
    assert plot_learned_field(ax, model, train, resolution=15, title="t") is ax
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels.count("demonstrations") == 1 and labels.count("reproductions") == 1
    assert len(ax.get_lines()) == 2 * len(train) + 1  # + the attractor marker
    # Reproductions start at the demonstrations' starts.
    repro = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    np.testing.assert_allclose(repro[0].get_xydata()[0], train[0].pos[0])
    offsets = [c.get_offsets() for c in ax.collections if c.get_label().startswith("GP support")]
    assert len(offsets) == 1 and len(offsets[0]) == model.n_support_


def test_activation_plot_1d_band_and_2d_map():
    rng = np.random.default_rng(0)
    S = rng.uniform(0, 5, 40)
    H = np.clip(1 - (S - 2) / 2, 0, 1)
    m = fit_activation_from_samples(S, H, length_scale=0.8)
    ax = Figure().subplots()
    assert plot_activation(ax, m, (S, H)) is ax
    bands = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert len(bands) == 1
    # The band is mean +- 2 std: wider far from the samples than among them.
    verts = bands[0].get_paths()[0].vertices
    assert np.ptp(verts[:, 1]) > 0.5
    S2 = rng.uniform(0, 1, (60, 2))
    m2 = fit_activation_from_samples(S2, S2[:, 0], length_scale=[0.3, 0.3])
    ax2 = Figure().subplots()
    plot_activation(ax2, m2, (S2, S2[:, 0]))
    assert any(isinstance(c, QuadMesh) for c in ax2.collections)
    # Any activation without a GP draws its curve only.
    ax3 = Figure().subplots()
    plot_activation(ax3, ConstantActivation(0.3), s_range=(0, 1))
    np.testing.assert_allclose(ax3.get_lines()[0].get_ydata(), 0.3)


def test_learning_imports_neither_pybullet_nor_hydra_nor_pyplot():
    code = ("import sys, emds_lab.learning, emds_lab.bench.learning; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('pybullet', 'hydra') "
            "or m == 'matplotlib.pyplot']; print(bad); sys.exit(1 if bad else 0)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
