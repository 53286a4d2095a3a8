import numpy as np
import pytest

from emds_lab.ds import (
    EMDS,
    BumpLocality,
    GPActivation,
    LinearDS,
    Modulation,
    ProgrammedMap,
    SmoothStepActivation,
)
from emds_lab.learning import (
    estimate_activation,
    fit_activation_from_samples,
    fit_activation_from_velocities,
    load_activation_samples,
    load_model,
    make_demonstrations,
    save_activation_samples,
    save_model,
    stack_demonstrations,
)

OD = LinearDS(np.eye(2), np.zeros(2))


def _emds(center=(0.5, 0.0), radius=0.6, activation=None):
    pm = ProgrammedMap(2, np.deg2rad(80), BumpLocality(np.array(center), radius), speed_factor=2.0)
    return EMDS(OD, Modulation(pm), activation)


def test_eq6_recovers_a_known_h_and_reports_skipped_points():
    rng = np.random.default_rng(0)
    emds = _emds()
    X = rng.uniform(-1, 1.2, (2000, 2))
    X[0] = 0.0  # the attractor: f = 0
    H = rng.uniform(0, 1, 2000)
    est = estimate_activation(emds, X, emds.velocity_at_h(X, H))
    counts = est.counts()
    assert est.reasons[0] == "small_f"
    # Outside the bump G_x does not depend on h: skipped as not injective.
    outside = np.linalg.norm(X - [0.5, 0.0], axis=1) >= 0.6
    assert np.all(est.reasons[outside] == "insensitive")
    assert counts["ok"] > 300 and counts["ok"] + counts["insensitive"] + counts["small_f"] == 2000
    err = np.abs(est.h - H)[est.valid]
    assert err.max() < 0.01  # measured 0.0026 (grid step 0.1)
    assert np.all(np.isnan(est.h[~est.valid]))
    h, valid, reasons = est  # unpacks as (h, valid, reasons)
    assert h.shape == valid.shape == reasons.shape == (2000,)


def test_eq6_with_noisy_velocities_and_a_sensitivity_threshold():
    rng = np.random.default_rng(1)
    emds = _emds()
    X = rng.uniform(-0.1, 1.1, (2000, 2))
    H = rng.uniform(0, 1, 2000)
    V = emds.velocity_at_h(X, H)
    V = V + 0.01 * np.linalg.norm(V, axis=1, keepdims=True) * rng.normal(size=V.shape)
    est = estimate_activation(emds, X, V, min_sensitivity=0.3)
    err = np.abs(est.h - H)[est.valid]
    assert est.valid.sum() > 200
    # 1 % velocity noise over a sensitivity >= 0.3 |f|: |dh| <~ 0.01 / 0.3 * 3 sigma.
    assert err.max() < 0.12 and err.mean() < 0.02  # measured max 0.068, mean 0.010


def test_eq6_flags_ambiguous_and_unexplained_points():
    class FullTurn:
        """Rotates by a full turn at l = 1: G_x(0) = G_x(1)."""

        dim = 2

        def rotation(self, X):
            return 2 * np.pi * np.ones(len(X))

        def speed(self, X):
            return np.zeros(len(X))

    emds = EMDS(OD, Modulation(FullTurn()))
    X = np.array([[1.0, 0.5], [0.3, -0.8]])
    est = estimate_activation(emds, X, OD(X))
    assert list(est.reasons) == ["ambiguous", "ambiguous"]
    # A velocity no h can produce (5x too fast, opposite direction).
    est = estimate_activation(_emds(center=(1.0, 0.0)), np.array([[1.0, 0.0]]),
                              np.array([[5.0, 0.0]]))
    assert list(est.reasons) == ["unexplained"]


def test_grid_validation():
    with pytest.raises(ValueError, match="grid must be increasing"):
        estimate_activation(_emds(), np.ones((2, 2)), np.ones((2, 2)), grid=np.array([0.5, 0.2]))


def test_hs_from_demonstrated_velocities_recovers_the_teacher_function():
    truth = SmoothStepActivation(1.0, 3.0, h0=1.0, h1=0.0)
    emds = _emds(center=(0.0, 0.0), radius=1.5, activation=truth)
    ang = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    demos = make_demonstrations(emds.velocity, np.column_stack([np.cos(ang), np.sin(ang)]),
                                0.05, 80, signal=lambda t: np.array([t]))
    X, Xdot, _ = stack_demonstrations(demos)
    S = np.concatenate([d.s for d in demos])
    model, est = fit_activation_from_velocities(emds, X, Xdot, S, length_scale=0.5,
                                                noise_std=0.02)
    assert est.valid.mean() > 0.9
    q = np.linspace(0, 4, 81)[:, None]
    assert np.abs(model(q) - truth(q)).max() < 0.02  # measured 0.0018


def test_teacher_samples_1d_and_2d():
    rng = np.random.default_rng(2)
    S = rng.uniform(0, 5, 80)
    truth = np.clip(1 - (S - 2) / 2, 0, 1)
    H = np.clip(truth + 0.03 * rng.normal(size=80), 0, 1)
    m = fit_activation_from_samples(S, H, length_scale=0.8, noise_std=0.05)
    q = np.linspace(0.2, 4.8, 50)
    assert np.abs(m(q[:, None]) - np.clip(1 - (q - 2) / 2, 0, 1)).max() < 0.12
    assert np.all((m(np.linspace(-10, 15, 100)[:, None]) >= 0))
    # 2-D signal (time since contact, angle), centred on 0.5 like the paper's Exp 2b.
    S2 = np.column_stack([rng.uniform(0, 5, 300), rng.uniform(-1, 1.8, 300)])

    def h2(s):
        return 0.5 + 0.5 * np.tanh(3 * (s[:, 1] - 0.4)) * np.exp(-s[:, 0])

    m2 = fit_activation_from_samples(S2, h2(S2), length_scale=[1.0, 0.5], noise_std=0.02,
                                     prior_mean=0.5)
    Q = np.column_stack([rng.uniform(0.5, 4.5, 200), rng.uniform(-0.8, 1.6, 200)])
    assert np.abs(m2(Q) - h2(Q)).max() < 0.08
    assert abs(m2(np.array([50.0, 50.0])) - 0.5) < 1e-6  # falls back to the prior mean


@pytest.mark.parametrize("optimize", [False, True])
def test_gp_activation_artifact_is_bit_identical(tmp_path, optimize):
    rng = np.random.default_rng(3)
    S = rng.uniform(0, 1, (40, 1))
    H = np.clip(1 - 1.3 * S[:, 0] + 0.05 * rng.normal(size=40), 0, 1)
    m = GPActivation(0.17, 1.3, 0.03, optimize=optimize).fit(S, H)
    back = load_model(save_model(tmp_path / "hs", m), "gp_activation")
    Q = np.linspace(-0.5, 1.5, 300)[:, None]
    mean, std = m.predict(Q, return_std=True)
    mean2, std2 = back.predict(Q, return_std=True)
    assert np.array_equal(mean, mean2) and np.array_equal(std, std2)
    assert np.array_equal(m(Q), back(Q))


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_samples_files(tmp_path, suffix):
    rng = np.random.default_rng(4)
    S, H = rng.normal(size=(20, 2)), rng.uniform(0, 1, 20)
    S1, H1 = load_activation_samples(save_activation_samples(tmp_path / f"s{suffix}", S, H))
    np.testing.assert_array_equal(S1, S)
    np.testing.assert_array_equal(H1, H)
    np.savez(tmp_path / "bad.npz", s=S, h=H + 2)
    with pytest.raises(ValueError, match=r"'h' must lie in \[0, 1\]"):
        load_activation_samples(tmp_path / "bad.npz")
    (tmp_path / "bad.csv").write_text("t,h\n1,0.5\n")
    with pytest.raises(ValueError, match="needs columns 's0'"):
        load_activation_samples(tmp_path / "bad.csv")
    (tmp_path / "one.csv").write_text("s,h\n1,0.5\n2,0.25\n")
    S1, H1 = load_activation_samples(tmp_path / "one.csv")
    assert S1.shape == (2, 1) and H1.tolist() == [0.5, 0.25]
