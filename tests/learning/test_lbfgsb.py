"""SEDS's L-BFGS-B driver (``learning._lbfgsb``): scipy's iterates without its wrappers."""

import numpy as np
import pytest
from scipy.optimize import minimize

import emds_lab.learning.seds as seds_module
from emds_lab.learning import SEDS, _lbfgsb, stack_demonstrations
from emds_lab.learning._lbfgsb import minimize_lbfgsb
from emds_lab.learning._seds_objective import Layout, box_bounds, objective
from emds_lab.learning.seds import FTOL
from emds_lab.learning.synthetic import handwriting_demonstrations

needs_fast = pytest.mark.skipif(
    not _lbfgsb.FAST, reason="this scipy's L-BFGS-B routine has another interface: "
    "minimize_lbfgsb calls scipy.optimize.minimize (nothing of its own to test)")


def _seds_problem(case: int):
    """SEDS's loss on random standardised data, its bounds and a start inside them."""
    rng = np.random.default_rng(case)
    n, K = int(rng.integers(20, 400)), int(rng.integers(1, 6))
    Z = rng.normal(size=(n, 2))
    Y = -Z @ np.array([[1.0, -0.8], [0.8, 1.0]]) + 0.3 * rng.normal(size=(n, 2))
    lay = Layout(K, 2)
    bounds = box_bounds(lay, Z, 1e-3)
    x0 = 0.3 * rng.normal(size=lay.size)
    return objective, x0, (Z, Y, lay, 0.3, 1.0 / (n * np.mean(np.sum(Y**2, axis=1))),
                            20.0), bounds


@needs_fast
@pytest.mark.parametrize("case", range(8))
@pytest.mark.parametrize("maxiter", [5, 60, 500])
def test_the_iterates_are_scipys(case, maxiter):
    """The same point, loss, iteration count and status as ``minimize`` to the last bit:
    stopped by the iteration cap (5, 60) or converged (500)."""
    fun, x0, args, bounds = _seds_problem(case)
    ref = minimize(fun, x0, args=args, jac=True, method="L-BFGS-B", bounds=bounds,
                   options={"maxiter": maxiter, "ftol": FTOL})
    ours = minimize_lbfgsb(fun, x0, args, bounds, maxiter, FTOL)
    assert np.array_equal(ours.x, ref.x)
    assert ours.fun == ref.fun
    assert (ours.nit, ours.status, ours.success) == (ref.nit, ref.status, ref.success)
    assert ours.message == ref.message
    assert np.array_equal(ours.jac, ref.jac)


@needs_fast
def test_bounds_hold_and_a_start_outside_them_is_clipped():
    """A start outside the box is clipped into it first (as ``minimize`` does); every
    bound kind (none, lower only, upper only, both) is kept."""
    def fun(x):
        return float(np.sum((x - 3.0) ** 2)), 2.0 * (x - 3.0)

    bounds = [(None, None), (0.0, None), (None, 1.0), (-1.0, 2.0)]
    x0 = np.array([10.0, -5.0, 7.0, -9.0])
    ref = minimize(fun, x0, jac=True, method="L-BFGS-B", bounds=bounds,
                   options={"maxiter": 100, "ftol": FTOL})
    ours = minimize_lbfgsb(fun, x0, (), bounds, 100, FTOL)
    assert np.array_equal(ours.x, ref.x)
    np.testing.assert_allclose(ours.x, [3.0, 3.0, 1.0, 2.0], atol=1e-6)
    assert ours.status == 0 and "CONVERGENCE" in ours.message


def test_an_empty_box_is_a_clear_error(monkeypatch):
    """A lower bound above its upper one is a ValueError naming the bounds, from the
    driver and from ``minimize``, which it hands over to with another scipy."""
    for fast in (_lbfgsb.FAST, False):
        monkeypatch.setattr(_lbfgsb, "FAST", fast)
        with pytest.raises(ValueError, match="(lower|upper) bound"):
            minimize_lbfgsb(lambda x: (0.0, 0 * x), np.zeros(2), (), [(0, 1), (2, 1)], 10,
                            FTOL)


def test_without_the_fast_routine_it_is_minimize(monkeypatch):
    """With another scipy (``FAST`` False) the driver hands over to ``minimize``."""
    fun, x0, args, bounds = _seds_problem(3)
    ref = minimize(fun, x0, args=args, jac=True, method="L-BFGS-B", bounds=bounds,
                   options={"maxiter": 40, "ftol": FTOL})
    monkeypatch.setattr(_lbfgsb, "FAST", False)
    ours = minimize_lbfgsb(fun, x0, args, bounds, 40, FTOL)
    assert np.array_equal(ours.x, ref.x) and ours.nit == ref.nit


@needs_fast
def test_seds_fits_the_same_model_with_either_driver(monkeypatch):
    """A whole SEDS fit (K chosen by held-out demonstrations, 21 optimisations): the same
    parameters and held-out errors to the last bit with ``scipy.optimize.minimize``."""
    demos = handwriting_demonstrations("s_curve", np.random.default_rng(201), unit=1e-3)
    X, V, g = stack_demonstrations(demos[:4])
    ours = SEDS(max_components=4).fit(X, V, g)

    def scipy_lbfgsb(fun, x0, args, bounds, maxiter, ftol):
        return minimize(fun, x0, args=args, jac=True, method="L-BFGS-B", bounds=bounds,
                        options={"maxiter": maxiter, "ftol": ftol})

    monkeypatch.setattr(seds_module, "minimize_lbfgsb", scipy_lbfgsb)
    theirs = SEDS(max_components=4).fit(X, V, g)
    assert ours.cv_errors_ == theirs.cv_errors_
    assert (ours.loss_, ours.n_iter_) == (theirs.loss_, theirs.n_iter_)
    for name in ("priors_", "means_", "covariances_", "A_"):
        assert np.array_equal(getattr(ours, name), getattr(theirs, name)), name
