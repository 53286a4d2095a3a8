"""The shared convergence check: integrators, horizons, early stops, the coarse-to-fine
schedule, and what it reports per start."""

import numpy as np
import pytest

from emds_lab.learning import ConvergenceReport, StableLinearDS, converges


def _linear(rate=1.0):
    return lambda X: -rate * X


def _sink_at(c):
    """Flows to the origin except near c, where a second sink holds starts."""
    c = np.asarray(c, float)

    def f(X):
        d = X - c
        near = np.linalg.norm(d, axis=1, keepdims=True) < 0.3
        return np.where(near, -d, -X)
    return f


STARTS = np.array([[1.0, 0.0], [0.0, -2.0], [0.5, 0.5]])


@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_every_start_of_a_stable_linear_field_arrives_when_theory_says(method):
    r = converges(_linear(), STARTS, 0.01, attractor=np.zeros(2), tolerance=1e-2,
                  max_time=10.0, method=method)
    assert isinstance(r, ConvergenceReport) and r.all and r.miss == 0.0
    assert r.reached.all() and r.fraction == 1.0
    # |x(t)| = |x0| e^{-t}: within 1e-2 at t = log(100 |x0|), to a step or two
    expected = np.log(100 * np.linalg.norm(STARTS, axis=1))
    np.testing.assert_allclose(r.time, expected, atol=0.03)
    np.testing.assert_allclose(r.farthest, np.linalg.norm(STARTS, axis=1))
    assert np.all(r.closest <= r.final + 1e-15) and np.all(r.final < 1e-2)


def test_euler_and_rk4_differ_in_the_last_digits_only_as_expected():
    """One argument switches the integrator: Euler's error on x' = -x is O(dt)."""
    kw = dict(attractor=np.zeros(2), tolerance=1e-9, max_steps=100)
    rk4 = converges(_linear(), STARTS, 0.01, method="rk4", **kw).final
    euler = converges(_linear(), STARTS, 0.01, method="euler", **kw).final
    exact = np.linalg.norm(STARTS, axis=1) * np.exp(-1.0)
    np.testing.assert_allclose(rk4, exact, rtol=1e-9)
    np.testing.assert_allclose(euler, np.linalg.norm(STARTS, axis=1) * 0.99**100, rtol=1e-12)
    assert not np.allclose(euler, exact, rtol=1e-3)


def test_a_start_held_by_a_second_sink_is_a_miss_at_its_distance():
    f = _sink_at([1.0, 1.0])
    starts = np.array([[1.1, 1.0], [0.0, 1.0]])
    r = converges(f, starts, 0.05, attractor=np.zeros(2), tolerance=1e-2, max_time=20.0)
    assert r.reached.tolist() == [False, True]
    assert r.miss == pytest.approx(np.sqrt(2.0), rel=1e-6) and not r.all
    assert np.isnan(r.time[0]) and r.time[1] > 0


def test_stopping_early_keeps_the_verdict_and_saves_steps():
    calls = []

    def counted(X):
        calls.append(len(X))
        return _sink_at([1.0, 1.0])(X)

    starts = np.array([[1.1, 1.0], [0.0, 1.0]])
    kw = dict(attractor=np.zeros(2), tolerance=1e-2, max_time=200.0)
    full = converges(counted, starts, 0.05, **kw)
    n_full, calls[:] = len(calls), []
    early = converges(counted, starts, 0.05, stop_early=2.0, **kw)
    # stopped while the trapped start still closes in on its sink
    assert early.miss == pytest.approx(full.miss, rel=1e-3) and len(calls) < n_full / 10
    assert not early.reached[0]


def test_a_diverging_start_is_inf_and_the_others_go_on_unless_stopping_early():
    def f(X):
        V = -X.copy()
        with np.errstate(over="ignore", invalid="ignore"):
            V[X[:, 0] > 5.0] = X[X[:, 0] > 5.0] ** 3  # blows up right of x = 5
        return V

    starts = np.array([[6.0, 0.0], [1.0, 1.0]])
    kw = dict(attractor=np.zeros(2), tolerance=1e-2, max_time=20.0)
    r = converges(f, starts, 0.05, **kw)
    assert r.final[0] == np.inf and r.reached.tolist() == [False, True] and r.miss == np.inf
    stopped = converges(f, starts, 0.05, stop_early=1.0, **kw)
    assert stopped.miss == np.inf and not stopped.reached.any()


def test_coarse_steps_hand_over_to_the_fine_step_near_the_attractor():
    """Coarse steps far out, the fine step within the hand-over radius, starts within the
    settle radius done: the same verdict as the fine step throughout, fewer evaluations."""
    calls = []

    def counted(X):
        calls.append(len(X))
        return -X

    starts = np.random.default_rng(0).uniform(-3, 3, (20, 2))
    kw = dict(attractor=np.zeros(2), tolerance=1e-2, max_time=20.0)
    fine = converges(counted, starts, 0.01, **kw)
    n_fine, calls[:] = sum(calls), []
    mixed = converges(counted, starts, 0.01, coarse_step=0.2, handoff_radius=0.2,
                      settle_radius=0.05, stop_early=2.0, **kw)
    assert fine.all and mixed.all and mixed.reached.all()
    assert sum(calls) < n_fine / 5
    assert np.all(mixed.closest < 0.05)


def test_a_fitted_learner_is_called_through_predict():
    X = np.random.default_rng(1).normal(size=(40, 2))
    od = StableLinearDS().fit(X, -X)
    r = converges(od, X[:5], 0.05, attractor=od.attractor, tolerance=1e-3, max_time=30.0)
    assert r.all


@pytest.mark.parametrize("kw, match", [
    (dict(method="midpoint", max_time=1.0), "method must be one of"),
    (dict(), "exactly one of max_time and max_steps"),
    (dict(max_time=1.0, max_steps=10), "exactly one of max_time and max_steps"),
])
def test_bad_arguments_are_one_clear_error(kw, match):
    with pytest.raises(ValueError, match=match):
        converges(_linear(), STARTS, 0.1, attractor=np.zeros(2), tolerance=0.1, **kw)
