"""Paper Fig. 6 (the search seen from above) and ``emds-lab-replay --animate``.

The figure is drawn from the trajectory alone: the hand's path, the particle clouds with
their weights, the true and estimated poses and the contacts all come back from the log,
so a replay redraws the very same PNG. The animation writes one bounded GIF where the user
says and nothing else; a log it cannot animate gives one line and exit 2.
"""

import os
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

from emds_lab.experiments.exp1.plots import (
    PARTICLES_TOPIC,
    cloud_at,
    fig6_instants,
    object_footprint,
    plot_fig6,
    primitive_outline,
)
from emds_lab.tasks.animate import MAX_FRAMES, MIN_FRAMES, frame_steps
from emds_lab.tasks.base import Task
from emds_lab.tasks.loop import Trajectory
from tests.conftest import REPO


def run(module, *args, cwd):
    env = {**os.environ, "MPLBACKEND": "Agg", "HYDRA_FULL_ERROR": "0"}
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True,
                          timeout=600, env=env, cwd=cwd)


def search_trajectory(n=300):
    """A hand moving to an object at (0.6, 0.05) that it touches from t = 1 s on; a cloud
    every 20 steps whose weights concentrate on the object."""
    t = np.linspace(0.0, 3.0, n)
    goal = np.array([0.6, 0.05, 0.7])
    x = np.linspace([0.45, -0.25, 0.77], goal, n)
    touching = t >= 1.0
    extra = {"object_x": np.full(n, 0.6), "object_y": np.full(n, 0.05),
             "object_yaw": np.full(n, 0.3), "estimate_x": 0.6 + 0.1 * np.exp(-t),
             "estimate_y": np.full(n, 0.0), "estimate_yaw": np.zeros(n),
             "contact_x": np.where(touching, 0.58, np.nan),
             "contact_y": np.where(touching, 0.03, np.nan)}
    rng = np.random.default_rng(0)
    clouds = []
    for k in range(0, n, 20):
        pts = rng.uniform([0.5, -0.1, 0.6], [0.7, 0.1, 0.6], (50, 3))
        w = np.exp(-np.sum((pts[:, :2] - [0.6, 0.05]) ** 2, axis=1) / 0.01 * t[k])
        clouds.append((float(t[k]), np.column_stack([pts, w / w.sum()])))
    h = np.clip(t - 1.5, 0, 1)
    return Trajectory(t=t, x=x, xdot=np.gradient(x, axis=0), xdot_des=np.gradient(x, axis=0),
                      s=(1 - h)[:, None], h=h, attractor=np.tile(goal, (n, 1)), extra=extra,
                      clouds={PARTICLES_TOPIC: clouds})


def test_footprints_of_the_built_in_objects():
    from omegaconf import OmegaConf

    def extent(name):
        cfg = OmegaConf.create({"plant": {"world": {"objects": [{"name": name, "spec": None}]}}})
        pts = np.vstack(object_footprint(cfg))
        return pts.min(axis=0), pts.max(axis=0)

    lo, hi = extent("cylinder")  # radius 4 cm, upright
    assert lo == pytest.approx([-0.04, -0.04], abs=1e-3) and hi == pytest.approx([0.04, 0.04],
                                                                                 abs=1e-3)
    lo, hi = extent("drill")  # battery 11 cm x 7.5 cm; body and chuck along +x to 17 cm
    assert lo == pytest.approx([-0.06, -0.0375], abs=2e-3) and hi[0] == pytest.approx(0.17,
                                                                                       abs=1e-3)
    # a lying cylinder is seen from above as a rectangle, 2 r wide and h long
    lying = primitive_outline("cylinder", (0.02, 0.2), orientation=(0, np.sin(np.pi / 4), 0,
                                                                     np.cos(np.pi / 4)))
    assert np.ptp(lying, axis=0) == pytest.approx([0.2, 0.04], abs=1e-6)
    assert len(object_footprint(None)) == 1  # no config: a default circle


def test_panels_are_start_first_contact_switch_and_end():
    traj = search_trajectory()
    k = fig6_instants(traj)
    first_touch = int(np.flatnonzero(np.isfinite(traj.extra["contact_x"]))[0])
    switch = int(np.flatnonzero(traj.h >= 0.5)[0])
    assert k == [0, first_touch, switch, len(traj.t) - 1]
    assert cloud_at(traj, traj.t[first_touch]) is traj.clouds[PARTICLES_TOPIC][5][1]
    quiet = search_trajectory()
    quiet.extra["contact_x"][:] = np.nan
    assert len(set(fig6_instants(quiet))) == 4  # a missing event: an evenly spaced step


def test_fig6_shows_path_particles_poses_and_contacts(tmp_path, monkeypatch):
    figures = []
    real = Figure.savefig
    monkeypatch.setattr(Figure, "savefig",
                        lambda self, *a, **kw: (figures.append(self), real(self, *a, **kw))[1])
    traj = search_trajectory()
    path = plot_fig6(traj, tmp_path / "fig6_search.png", object_footprint(None), "toy")
    assert path.stat().st_size > 20_000
    fig = figures[-1]
    axes = [a for a in fig.axes if a.get_label() != "<colorbar>"]
    assert len(axes) == 4 and [a.get_title()[:3] for a in axes] == ["(a)", "(b)", "(c)", "(d)"]
    for ax in axes:
        assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
    legend = [t.get_text() for t in axes[0].get_legend().get_texts()]
    for wanted in ("particles", "true pose", "estimated pose", "hand path", "contacts"):
        assert any(wanted in text for text in legend), (wanted, legend)
    (cbar,) = [a for a in fig.axes if a.get_label() == "<colorbar>"]
    assert "weight" in cbar.get_ylabel()
    # the particles are coloured by their weight relative to the heaviest
    last = axes[3].collections[0]
    w = traj.clouds[PARTICLES_TOPIC][-1][1][:, 3]
    assert np.sort(np.asarray(last.get_array())) == pytest.approx(np.sort(w / w.max()))
    # contacts so far: none before the first touch, one per touching step at the end
    contacts = [ln for ln in axes[0].lines if ln.get_label() == "contacts"]
    assert contacts[0].get_xdata().size == 0
    contacts = [ln for ln in axes[3].lines if ln.get_label() == "contacts"]
    assert contacts[0].get_xdata().size == int(np.isfinite(traj.extra["contact_x"]).sum())


def test_frame_counts_are_bounded():
    assert frame_steps(5).size == MIN_FRAMES  # a short run repeats frames
    assert frame_steps(100_000).size == MAX_FRAMES
    steps = frame_steps(1000, 60)
    assert steps.size == 60 and steps[0] == 0 and steps[-1] == 999
    assert np.all(np.diff(steps) >= 0)


def test_a_task_without_animation_says_so(tmp_path):
    with pytest.raises(ValueError, match="has no animation"):
        Task("avoid_over", 1.0).animate(search_trajectory(), tmp_path / "a.gif")


@pytest.fixture(scope="module")
def exp1_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("exp1") / "run"
    proc = run("emds_lab.cli.main", "task.duration=3", f"hydra.run.dir={d}", cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return d


def test_the_main_job_draws_fig6_and_a_replay_redraws_it(exp1_run, tmp_path):
    assert (exp1_run / "fig6_search.png").stat().st_size > 20_000
    proc = run("emds_lab.cli.replay", str(exp1_run), "--plot", str(tmp_path), cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "fig6_search.png").read_bytes() == \
        (exp1_run / "fig6_search.png").read_bytes()


def test_animate_writes_one_bounded_gif_and_nothing_else(exp1_run, tmp_path):
    work, out = tmp_path / "cwd", tmp_path / "elsewhere"
    work.mkdir()
    out.mkdir()
    before = sorted(p.name for p in exp1_run.iterdir())
    proc = run("emds_lab.cli.replay", str(exp1_run), "--animate", str(out / "search.gif"),
               cwd=work)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["search.gif"]
    assert not list(work.iterdir()) and sorted(p.name for p in exp1_run.iterdir()) == before
    with Image.open(out / "search.gif") as gif:
        assert MIN_FRAMES <= gif.n_frames <= MAX_FRAMES
        assert gif.size[0] <= 640 and gif.size[1] <= 480


@pytest.mark.parametrize("target, message", [
    ("search.png", "expected a file name ending in .gif"),
    ("missing/search.gif", "does not exist"),
])
def test_animate_refuses_a_bad_target_in_one_line(exp1_run, tmp_path, target, message):
    proc = run("emds_lab.cli.replay", str(exp1_run), "--animate", str(tmp_path / target),
               cwd=tmp_path)
    assert proc.returncode == 2
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_rollouts_animate_and_other_logs_give_one_line(tmp_path):
    rollout = tmp_path / "fig1a"
    proc = run("emds_lab.cli.main", "task=fig1a", "task.duration=0.2", f"hydra.run.dir={rollout}",
               cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-2000:]
    proc = run("emds_lab.cli.replay", str(rollout), "--animate", str(tmp_path / "fig1a.gif"),
               cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    with Image.open(tmp_path / "fig1a.gif") as gif:
        assert gif.n_frames == 41 and gif.size == (640, 480)  # one per step of 5 ms
    other = tmp_path / "avoid_over"
    proc = run("emds_lab.cli.main", "task=avoid_over", "task.duration=0.3", "task.plot=false",
               "log.scene_every=1000", f"hydra.run.dir={other}", cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-2000:]
    proc = run("emds_lab.cli.replay", str(other), "--animate", str(tmp_path / "other.gif"),
               cwd=REPO)
    assert proc.returncode == 2 and "has no animation" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert not (tmp_path / "other.gif").exists()
