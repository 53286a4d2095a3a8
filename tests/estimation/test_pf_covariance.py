"""The pf_covariance s-source: ~1 at the prior, small when converged."""

import numpy as np
import pytest

from emds_lab.estimation.belief import make_belief
from emds_lab.signals.pf_covariance import NORMS, PRIOR_SIGMA, PFCovarianceSignal
from emds_lab.types import Signal


def _belief(particles):
    n = len(particles)
    return make_belief(particles, np.full(n, 1.0 / n), updated=False)


@pytest.mark.parametrize("norm", NORMS)
def test_prior_box_gives_one_and_a_tight_cloud_gives_near_zero(norm):
    rng = np.random.default_rng(0)
    prior = np.column_stack([rng.uniform(-0.1, 0.1, 20000), rng.uniform(-0.1, 0.1, 20000),
                             rng.uniform(-np.pi / 2, np.pi / 2, 20000)])
    signal = PFCovarianceSignal(norm=norm)
    assert isinstance(signal, Signal) and signal.dim == 1
    s_prior = signal.update(0.0, None, _belief(prior))
    assert s_prior.shape == (1,)
    assert s_prior[0] == pytest.approx(1.0, abs=0.03)
    tight = np.column_stack([rng.normal(0.6, 0.005, 2000), rng.normal(0.0, 0.005, 2000),
                             rng.normal(0.0, 0.3, 2000)])
    s_tight = signal.update(0.0, None, _belief(tight))[0]
    assert s_tight == pytest.approx(0.005 / PRIOR_SIGMA, rel=0.1)  # yaw spread is ignored


def test_norms_differ_for_an_elongated_belief():
    rng = np.random.default_rng(1)
    ridge = np.column_stack([rng.normal(0, 0.04, 5000), rng.normal(0, 0.004, 5000),
                             np.zeros(5000)])
    values = {n: PFCovarianceSignal(norm=n).update(0.0, None, _belief(ridge))[0] for n in NORMS}
    assert values["max_eig"] == pytest.approx(0.04 / PRIOR_SIGMA, rel=0.05)
    assert values["max_eig"] > values["fro"] > values["trace_sqrt"] * 0.99
    assert values["trace_sqrt"] == pytest.approx(np.sqrt((0.04**2 + 0.004**2) / 2) / PRIOR_SIGMA,
                                                 rel=0.05)


def test_scale_and_errors():
    cloud = _belief(np.column_stack([np.linspace(-0.01, 0.01, 11), np.zeros(11), np.zeros(11)]))
    a = PFCovarianceSignal(scale=0.01).update(0.0, None, cloud)[0]
    b = PFCovarianceSignal(scale=0.02).update(0.0, None, cloud)[0]
    assert a == pytest.approx(2 * b)
    with pytest.raises(ValueError, match="belief"):
        PFCovarianceSignal().update(0.0, None, None)
    with pytest.raises(ValueError, match="norm"):
        PFCovarianceSignal(norm="det")
    with pytest.raises(ValueError, match="scale"):
        PFCovarianceSignal(scale=0.0)
