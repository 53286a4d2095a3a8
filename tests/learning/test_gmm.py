"""SEDS's Gaussian mixtures (``learning._gmm``): scikit-learn's EM, lean."""

import numpy as np
import pytest
from sklearn.mixture import GaussianMixture

import emds_lab.learning.seds as seds_module
from emds_lab.learning import SEDS, stack_demonstrations
from emds_lab.learning._gmm import gaussian_mixture
from emds_lab.learning.synthetic import handwriting_demonstrations


@pytest.mark.parametrize("case", range(12))
def test_the_mixture_is_scikit_learns(case):
    """Weights, means and covariances equal to ``GaussianMixture``'s (bit-identical with
    scikit-learn 1.9.1; to 1e-10 here, so a later scikit-learn that rounds differently
    does not fail the suite, while a different algorithm would)."""
    rng = np.random.default_rng(case)
    n, K = int(rng.integers(8, 400)), int(rng.integers(1, 7))
    X = np.vstack([rng.normal(size=(n, 4)) * rng.uniform(0.1, 3.0, 4) + 3 * rng.normal(size=4)
                   for _ in range(2)])
    seed = int(rng.integers(2**31 - 1))
    ref = GaussianMixture(K, covariance_type="full", reg_covar=1e-6, random_state=seed).fit(X)
    for ours, theirs in zip(gaussian_mixture(X, K, 1e-6, seed),
                            (ref.weights_, ref.means_, ref.covariances_)):
        np.testing.assert_allclose(ours, theirs, rtol=1e-10, atol=1e-12)


def test_more_components_than_points_is_a_clear_error():
    with pytest.raises(ValueError, match="n_components = 5, n_samples = 3"):
        gaussian_mixture(np.zeros((3, 2)), 5, 1e-6, 0)


def _sklearn_mixture(X, n_components, reg_covar, seed):
    """``gaussian_mixture``'s contract through scikit-learn's ``GaussianMixture``."""
    gm = GaussianMixture(n_components, covariance_type="full", reg_covar=reg_covar,
                         random_state=seed).fit(X)
    return gm.weights_, gm.means_, gm.covariances_


def test_seds_fits_the_same_model_from_either_mixture(monkeypatch):
    demos = handwriting_demonstrations("corners", np.random.default_rng(200), unit=1e-3)
    X, V, g = stack_demonstrations(demos[:4])
    ours = SEDS(n_components=3).fit(X, V, g)
    monkeypatch.setattr(seds_module, "gaussian_mixture", _sklearn_mixture)
    theirs = SEDS(n_components=3).fit(X, V, g)
    for name in ("priors_", "means_", "covariances_", "A_"):
        np.testing.assert_allclose(getattr(ours, name), getattr(theirs, name), rtol=1e-9,
                                   atol=1e-12 * np.max(np.abs(getattr(theirs, name))))
