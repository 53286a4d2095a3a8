"""Shared fixtures of the learning tests: synthetic demonstrations from known fields."""

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from emds_lab.learning import CurvedDS, make_demonstrations

from .helpers import HOLDOUT, circle_starts


@pytest.fixture(autouse=True, scope="module")
def _one_blas_thread():
    """Multi-threaded OpenBLAS on this shared 2-core machine made the many small matrix
    products of these tests 10-20x slower under load: use one BLAS thread here."""
    with threadpool_limits(limits=1, user_api="blas"):
        yield


@pytest.fixture(scope="session")
def curved_truth():
    return CurvedDS(np.zeros(2), rate=1.0, curl=2.0, width=0.5)


@pytest.fixture(scope="session")
def curved_demos(curved_truth):
    """12 demonstrations of the curved field (4 s at 25 Hz), slightly noisy positions."""
    rng = np.random.default_rng(0)
    return make_demonstrations(curved_truth, circle_starts(12), 0.04, 100, noise_std=0.002,
                               rng=rng)


@pytest.fixture(scope="session")
def split_demos(curved_demos):
    """8 training and 4 held-out demonstrations (held-out starts lie between training ones)."""
    train = [d for i, d in enumerate(curved_demos) if i not in HOLDOUT]
    test = [curved_demos[i] for i in HOLDOUT]
    return train, test


@pytest.fixture(scope="module")
def train_xy(split_demos):
    """The training demonstrations stacked: (X, Xdot, groups)."""
    from emds_lab.learning import stack_demonstrations

    return stack_demonstrations(split_demos[0])
