import numpy as np
import pytest
from scipy.optimize import check_grad

from emds_lab.ds import rollout
from emds_lab.learning import (
    SEDS,
    converges,
    dtw_distance,
    load_model,
    make_demonstrations,
    relative_velocity_error,
    save_model,
    stack_demonstrations,
)
from emds_lab.learning._seds_kernel import objective_2d
from emds_lab.learning._seds_objective import Layout, objective, objective_batched
from emds_lab.learning.synthetic import CurvedDS


@pytest.fixture(scope="module")
def seds_fit(split_demos):
    train, _ = split_demos
    X, Xdot, groups = stack_demonstrations(train)
    return SEDS(n_components=3, max_iter=300, random_state=0).fit(X, Xdot, groups)


@pytest.mark.parametrize("d", [2, 3])
def test_analytic_gradient_matches_finite_differences(d):
    rng = np.random.default_rng(d)
    lay = Layout(3, d)
    theta = 0.5 * rng.normal(size=lay.size)
    Z, Y = rng.normal(size=(40, d)), rng.normal(size=(40, d))
    f = lambda th: objective(th, Z, Y, lay, 1e-3, 0.01, 0.5)[0]  # noqa: E731
    g = lambda th: objective(th, Z, Y, lay, 1e-3, 0.01, 0.5)[1]  # noqa: E731
    assert check_grad(f, g, theta) < 1e-5 * max(1.0, np.linalg.norm(g(theta)))


@pytest.mark.parametrize("K, n, rate_cap", [(1, 60, 0.5), (4, 60, 0.5), (4, 60, 100.0),
                                             (6, 3, 0.5), (2, 900, 2.0)])
def test_the_compiled_2d_objective_equals_the_batched_one(K, n, rate_cap):
    """The compiled 2-D loss and gradient (what ``objective`` runs in 2-D) are the batched
    numpy ones, rate cap active or not, for parameters near the bounds as well."""
    rng = np.random.default_rng(K + n)
    lay = Layout(K, 2)
    Z, Y = rng.normal(size=(n, 2)), rng.normal(size=(n, 2))
    for spread in (0.3, 1.0, 3.0):
        theta = spread * rng.normal(size=lay.size)
        Jk, gk = objective(theta, Z, Y, lay, 0.1, 1.0 / n, rate_cap)
        Jb, gb = objective_batched(theta, Z, Y, lay, 0.1, 1.0 / n, rate_cap)
        assert Jk == pytest.approx(Jb, rel=1e-12)
        np.testing.assert_allclose(gk, gb, rtol=1e-10, atol=1e-12 * np.abs(gb).max())
    assert objective(theta, Z, Y, lay, 0.1, 1.0 / n, rate_cap)[0] == objective_2d(
        theta, Z, Y, K, 0.1, 1.0 / n, rate_cap)[0]  # the 2-D path is the kernel


def test_heldout_accuracy(seds_fit, split_demos):
    """Velocity error and DTW distance of reproductions on held-out demonstrations."""
    train, test = split_demos
    Xt, Xdt, _ = stack_demonstrations(test)
    err = relative_velocity_error(seds_fit.predict, Xt, Xdt)
    assert err < 0.05, err  # measured about 0.017
    for demo in test:
        traj = rollout(lambda _t, x: seds_fit(x), demo.pos[0], 0.04, len(demo) - 1)
        assert dtw_distance(traj, demo.pos) < 0.01  # measured 0.0031-0.0035 (start radius 1)
        assert np.linalg.norm(traj[-1]) < 0.03  # demos end at 0.018 after 4 s


def test_stable_by_construction(seds_fit):
    """Every A_k has a negative definite symmetric part; z . f(z) < 0 everywhere."""
    for A in seds_fit.A_:
        assert np.linalg.eigvalsh(A + A.T).max() < 0
    rng = np.random.default_rng(0)
    Z = rng.uniform(-20, 20, (20000, 2))
    assert np.all(np.sum(Z * seds_fit.predict(Z), axis=1) < 0)


def test_converges_from_many_start_points(seds_fit):
    """Global asymptotic stability checked numerically: 100 starts, up to 20x the demo scale."""
    rng = np.random.default_rng(1)
    radii = np.exp(rng.uniform(np.log(0.05), np.log(20.0), 100))
    ang = rng.uniform(0, 2 * np.pi, 100)
    X0 = np.column_stack([radii * np.cos(ang), radii * np.sin(ang)])
    # all starts at once, RK4 for 300 s
    report = converges(seds_fit, X0 + seds_fit.attractor, 0.1, attractor=seds_fit.attractor,
                       tolerance=1e-6, max_time=300.0)
    assert np.all(report.farthest <= np.linalg.norm(X0, axis=1) * (1 + 1e-6))  # bounded
    assert report.all, report.final.max()  # every start within 1e-6 at the end


def test_heldout_selection_and_seeded_reproducibility(split_demos):
    train, _ = split_demos
    X, Xdot, groups = stack_demonstrations(train)  # 8 demos: held-out ones lie between others
    a = SEDS(n_components=None, max_components=3, max_iter=150, random_state=5).fit(X, Xdot, groups)
    b = SEDS(n_components=None, max_components=3, max_iter=150, random_state=5).fit(X, Xdot, groups)
    errs = a.cv_errors_
    assert len(errs) == 3 and a.n_components_ == next(
        k for k, e in enumerate(errs, 1) if e <= 1.02 * min(errs) + 1e-6)
    assert a.n_components_ > 1  # one linear expert cannot fit the curved field
    assert np.array_equal(a.A_, b.A_)


def test_attractor_move_translates_field_and_artifact_is_bit_identical(seds_fit, tmp_path):
    rng = np.random.default_rng(3)
    Q = rng.uniform(-1, 1, (200, 2))
    path = save_model(tmp_path / "od", seds_fit)
    back = load_model(path)
    assert isinstance(back, SEDS) and np.array_equal(back.predict(Q), seds_fit.predict(Q))
    shift = np.array([2.0, -1.0])
    back.attractor = seds_fit.attractor + shift
    np.testing.assert_allclose(back.predict(Q + shift), seds_fit.predict(Q), atol=1e-12)
    np.testing.assert_allclose(back(back.attractor), 0.0, atol=1e-15)


def test_three_dimensional_fit():
    truth = CurvedDS(np.array([0.1, 0.0, -0.2]), curl=1.0)
    rng = np.random.default_rng(0)
    starts = truth.attractor + np.array([1.0, 0.0, 0.5]) + rng.uniform(-0.25, 0.25, (9, 3))
    demos = make_demonstrations(truth, starts, 0.05, 80)
    train = [d for i, d in enumerate(demos) if i % 3]
    X, Xdot, groups = stack_demonstrations(train)
    Xt, Xdt, _ = stack_demonstrations(demos[::3])
    m = SEDS(n_components=3, max_iter=300).fit(X, Xdot, groups)
    assert relative_velocity_error(m.predict, X, Xdot) < 0.1  # measured 0.048
    assert relative_velocity_error(m.predict, Xt, Xdt) < 0.2  # measured 0.105
    Z = rng.uniform(-5, 5, (5000, 3))
    assert np.all(np.sum(Z * m.predict(Z + m.attractor), axis=1) < 0)
