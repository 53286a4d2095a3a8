import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

from emds_lab.ds import LinearDS
from emds_lab.learning import (
    StableLinearDS,
    converges,
    load_model,
    make_demonstrations,
    save_model,
)
from emds_lab.learning.stable_linear import _project_stable


def _data(A, x_star, n=300, noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, A.shape[0])) + x_star
    Y = -(X - x_star) @ A.T + noise * rng.normal(size=X.shape)
    return X, Y


def test_recovers_a_stable_system():
    A = np.array([[2.0, 1.5], [-1.0, 1.0]])
    X, Y = _data(A, np.array([1.0, 2.0]), noise=0.01)
    m = StableLinearDS(attractor_init=[1.0, 2.0]).fit(X, Y)
    np.testing.assert_allclose(m.A_, A, atol=5e-3)
    assert m.predict(X).shape == X.shape and m(X[0]).shape == (2,)


def test_unstable_truth_gives_the_constrained_optimum():
    A_true = np.array([[2.0, 3.5], [0.0, -0.4]])  # symmetric part indefinite
    X, Y = _data(A_true, np.zeros(2))
    m = StableLinearDS(attractor_init=[0.0, 0.0], margin=1e-2).fit(X, Y)
    sym_eigs = np.linalg.eigvalsh(0.5 * (m.A_ + m.A_.T))
    assert sym_eigs.min() >= 1e-2 - 1e-9
    # Optimality of the convex problem: A is a fixed point of the projected gradient
    # step, and no random feasible matrix does better.
    n = X.shape[0]
    W = -m.A_
    grad = (W @ (X.T @ X) - Y.T @ X) / n
    np.testing.assert_allclose(_project_stable(W - 0.01 * grad, 1e-2), W, atol=1e-6)

    def loss(A):
        return np.mean(np.sum((Y + X @ A.T) ** 2, axis=1))

    rng = np.random.default_rng(1)
    for _ in range(200):
        cand = -_project_stable(W + 0.3 * rng.normal(size=(2, 2)), 1e-2)
        assert loss(cand) >= loss(m.A_) - 1e-12


def test_globally_stable_from_many_starts_and_attractor_moves():
    A_true = np.array([[0.2, 2.0], [-2.5, -0.3]])
    X, Y = _data(A_true, np.zeros(2), noise=0.05)
    m = StableLinearDS(attractor_init=np.zeros(2)).fit(X, Y)
    rng = np.random.default_rng(2)
    X = rng.uniform(-5, 5, (5000, 2))
    # |x - x*|^2 is a Lyapunov function: x . f(x) <= -margin |x|^2 everywhere.
    assert np.all(np.sum(X * m.predict(X), axis=1) <= -m.margin_ * np.sum(X**2, axis=1) + 1e-12)
    start = np.linalg.norm(X[:5], axis=1)
    report = converges(m, X[:5], 0.05, attractor=np.zeros(2), tolerance=1e-6 * start.min(),
                       max_steps=4000)
    assert report.all and np.all(report.final < 1e-6 * start)
    m.attractor = [1.0, -1.0]
    np.testing.assert_allclose(m([1.0, -1.0]), 0.0)
    np.testing.assert_allclose(m([2.0, -1.0]), -m.A_[:, 0])


def test_attractor_from_demonstration_ends_and_linear_ds(tmp_path):
    truth = LinearDS(np.array([[1.0, 0.3], [-0.3, 2.0]]), np.array([0.5, -0.5]))
    demos = make_demonstrations(truth, [[2.0, 1.0], [-1.0, 2.0], [1.0, -2.0]], 0.05, 200)
    X = np.concatenate([d.pos for d in demos])
    Y = np.concatenate([d.vel for d in demos])
    groups = np.repeat(np.arange(3), 201)
    m = StableLinearDS().fit(X, Y, groups)
    np.testing.assert_allclose(m.attractor, truth.attractor, atol=1e-3)
    np.testing.assert_allclose(m.A_, truth.A, atol=1e-3)
    lin = m.to_linear_ds()
    np.testing.assert_allclose(lin(X), m.predict(X), atol=1e-12)
    path = save_model(tmp_path / "lin", m)
    back = load_model(path, "stable_linear_ds")
    assert np.array_equal(back.predict(X), m.predict(X))


def test_input_errors():
    with pytest.raises(ValueError, match="y must have the shape of X"):
        StableLinearDS().fit(np.zeros((5, 2)), np.zeros((5, 3)))
    with pytest.raises(ValueError, match="finite"):
        StableLinearDS().fit(np.full((5, 2), np.nan), np.zeros((5, 2)))
    with pytest.raises(NotFittedError, match="not fitted"):
        StableLinearDS().predict(np.zeros((1, 2)))
