"""The scripted teacher and the shipped h_s: near 0 at high uncertainty, near 1 at low."""

import numpy as np

from emds_lab.estimation import make_belief
from emds_lab.experiments.exp1.teach_hs import ScriptedTeacher, TeacherConfig, particle_spread
from emds_lab.tasks.components import gp_activation, load_samples
from emds_lab.tasks.schemas import data_path


def _belief(sigma: float, rng) -> object:
    particles = np.column_stack([rng.normal(0.6, sigma, 2000), rng.normal(0.0, sigma, 2000),
                                 np.zeros(2000)])
    return make_belief(particles, np.full(2000, 1 / 2000), updated=True)


def test_teacher_reads_the_particle_spread_with_lag_and_noise():
    rng = np.random.default_rng(3)
    cfg = TeacherConfig(sigma_high=0.03, sigma_low=0.008, lag_s=0.5, noise_std=0.05)
    teacher = ScriptedTeacher(cfg, np.random.default_rng(0))
    wide, tight = _belief(0.05, rng), _belief(0.003, rng)
    assert abs(particle_spread(tight) - 0.003) < 0.0005
    hs = [teacher.update(0.01, wide) for _ in range(100)]
    assert max(hs) < 0.2  # searching: slider low, only noise
    hs = [teacher.update(0.01, tight) for _ in range(300)]
    assert hs[5] < 0.4  # lag: not there at once
    assert np.mean(hs[-100:]) > 0.9
    assert 0.01 < np.std(hs[-100:]) < 0.1  # slider noise
    assert all(0.0 <= h <= 1.0 for h in hs)


def test_shipped_samples_and_fitted_hs_have_the_expected_shape():
    S, H = load_samples(data_path("exp1_teacher_samples.npz"))
    assert S.shape[1] == 1 and len(H) >= 200
    assert np.mean(H[S[:, 0] > 0.8]) < 0.1  # prior-like uncertainty: search
    assert np.mean(H[S[:, 0] < 0.1]) > 0.85  # localised: grasp
    model = gp_activation(samples=data_path("exp1_teacher_samples.npz"), length_scale=0.15,
                          noise_std=0.1)
    assert model(np.array([1.0])) < 0.15
    assert model(np.array([0.9])) < 0.25
    assert model(np.array([0.05])) > 0.85
    grid = np.linspace(0.05, 1.0, 20)[:, None]
    h = np.asarray(model(grid))
    assert h[0] > h[-1] + 0.7


def test_teaching_run_records_settled_samples_and_fits_hs(tmp_path):
    from hydra import compose, initialize_config_dir

    from emds_lab.paths import CONF_DIR
    from emds_lab.tasks.runner import run_task

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["task=teach_hs_exp1", "task.duration=8", "seed=2",
                                           "log.enabled=false", "task.plot=false"])
    res = run_task(cfg, tmp_path)
    S, H = load_samples(tmp_path / "teacher_samples.npz")
    assert res.metrics["n_samples"] == len(H) and 40 <= len(H) <= 81
    assert res.metrics["time_to_estimate"] is not None  # the teacher's run localises it
    # the loop ran with the teacher's h: low while searching, high once localised
    traj = res.trajectory
    assert traj.h[traj.t < 1.0].max() < 0.25 and traj.h[-50:].mean() > 0.8
    assert H[S[:, 0] > 0.8].max() < 0.25 and H[S[:, 0] < 0.12].mean() > 0.8
    assert (tmp_path / "fig4_hs.png").stat().st_size > 10_000


def test_a_sweep_worker_fits_the_gp_activation_once_per_samples_and_settings():
    from emds_lab.ds import GPActivation
    from emds_lab.tasks import components

    path = data_path("exp1_teacher_samples.npz")
    components._GP_FITS.clear()
    first = gp_activation(samples=path, length_scale=0.15, noise_std=0.1)
    again = gp_activation(samples=path, length_scale=0.15, noise_std=0.1)
    assert again is first  # the cached fit
    other = gp_activation(samples=path, length_scale=0.3, noise_std=0.1)
    assert other is not first
    S, H = components.load_samples(path)
    fresh = GPActivation(0.15, 1.0, 0.1, 0.0, False).fit(S, H)
    grid = np.linspace(-0.5, 2.0, 101)[:, None]
    assert np.array_equal(first(grid), fresh(grid))  # same model as fitting anew
    assert not np.array_equal(other(grid), fresh(grid))
