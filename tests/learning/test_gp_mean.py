"""The compiled posterior mean (GP-MDS's path) is the GP's posterior mean.

The reference is the sum written directly, ``s^2 sum_j exp(-|q - x_j|^2 / (2 l^2))
alpha_j``. The compiled loop adds its terms in another order and skips those below
``exp(-CUT)``, so it is held to within 1e-13 of the sum of the terms' magnitudes
``s^2 sum_j k_j |alpha_j|`` (the scale of the rounding) plus what the skipped terms can
add, ``exp(-CUT) s^2 sum_j |alpha_j|``. numpy's ``predict`` expands ``|a - b|^2`` into
``|a|^2 + |b|^2 - 2 a.b``, which loses digits when the inputs are many length scales
from the origin: measured 1e-12 relative at l = 0.02 on inputs in [-2, 2]."""

import numpy as np
import pytest

from emds_lab.learning._gp_kernel import CUT
from emds_lab.learning.gp import IncrementalGP


def _direct(gp, Q):
    D = Q[:, None, :] - gp.X_[None, :, :]
    K = gp.signal_std**2 * np.exp(-0.5 * np.sum(D * D, axis=2) / gp.length_scale**2)
    return K @ gp.alpha_, np.abs(K) @ np.abs(gp.alpha_)


def _off(gp, Q, out):
    """The largest difference from the direct sum in units of the tolerance (<= 1 passes)."""
    ref, magnitude = _direct(gp, Q)
    skipped = np.exp(-CUT) * gp.signal_std**2 * np.abs(gp.alpha_).sum(axis=0)
    return float(np.max(np.abs(out - ref) / (1e-13 * magnitude + skipped)))


@pytest.mark.parametrize("d, p", [(1, 1), (2, 2), (2, 1), (3, 4)])
@pytest.mark.parametrize("length_scale", [0.02, 0.1, 0.5, 5.0])
def test_predict_mean_is_the_posterior_mean(d, p, length_scale):
    """Inputs and outputs of any size, length scales from far below the data's spacing
    (most terms skipped) to far above it (none skipped); predict agrees to 1e-10."""
    rng = np.random.default_rng(10 * d + p)
    X, Y = rng.uniform(-1, 1, (300, d)), rng.normal(size=(300, p))
    gp = IncrementalGP.from_points(X, Y, length_scale, 1.3, 0.2)
    Q = np.vstack([rng.uniform(-2, 2, (150, d)), X[:20]])
    out = gp.predict_mean(Q)
    assert out.shape == (170, p)
    assert _off(gp, Q, out) <= 1.0
    ref = gp.predict(Q)
    assert np.max(np.abs(out - ref)) <= 1e-10 * np.max(np.abs(ref))


def test_predict_mean_of_an_incremental_gp_and_of_an_empty_one():
    """Points added one by one and a GP with no support point (zeros), from
    Fortran-ordered and non-contiguous inputs."""
    rng = np.random.default_rng(0)
    gp = IncrementalGP(0.3, 1.0, 0.1, n_outputs=2, input_dim=2)
    Q = np.asfortranarray(rng.uniform(-1, 1, (40, 2)))
    np.testing.assert_array_equal(gp.predict_mean(Q), np.zeros((40, 2)))
    for x, y in zip(rng.uniform(-1, 1, (50, 2)), rng.normal(size=(50, 2))):
        gp.add(x, y)
    assert _off(gp, Q, gp.predict_mean(Q)) <= 1.0
    assert _off(gp, Q[::2], gp.predict_mean(Q[::2])) <= 1.0


def test_only_negligible_terms_are_skipped():
    """A support point just inside the cut-off radius counts, one just outside does not,
    and what it would have added is below exp(-CUT) of its weight."""
    r = np.sqrt(2 * CUT)
    gp = IncrementalGP.from_points(np.array([[0.0, 0.0]]), np.array([[1.0, 1.0]]), 1.0, 1.0,
                                   0.5)
    inside, outside = gp.predict_mean(np.array([[0.999 * r, 0.0], [1.001 * r, 0.0]]))
    assert inside[0] > 0.0 and outside[0] == 0.0
    assert gp.predict(np.array([[1.001 * r, 0.0]]))[0, 0] < np.exp(-CUT) * gp.alpha_[0, 0]


def test_a_non_finite_query_gets_nan_as_from_predict():
    """The loop would skip a NaN or inf point's terms and return 0; it gets NaN, as numpy's
    ``predict`` gives, and the finite rows are unchanged."""
    rng = np.random.default_rng(5)
    gp = IncrementalGP.from_points(rng.normal(size=(30, 2)), rng.normal(size=(30, 2)), 0.5,
                                   1.0, 0.1)
    Q = np.array([[np.nan, 0.0], [0.1, 0.2], [np.inf, 0.0], [0.0, -np.inf]])
    out = gp.predict_mean(Q)
    assert np.isnan(out[[0, 2, 3]]).all() and np.isnan(gp.predict(Q)[[0, 2]]).all()
    np.testing.assert_array_equal(out[1], gp.predict_mean(Q[1:2])[0])
    assert _off(gp, Q[1:2], out[1:2]) <= 1.0
