"""SEDS on a handwriting-like shape: several initialisations of the final fit."""

import numpy as np
import pytest

from emds_lab.learning import SEDS, stack_demonstrations
from emds_lab.learning.synthetic import handwriting_demonstrations


@pytest.fixture(scope="module")
def loop_train():
    demos = handwriting_demonstrations("loop", np.random.default_rng(0), unit=1e-3)
    return stack_demonstrations(demos[:4])


def test_best_of_several_initialisations_escapes_poor_local_minima(loop_train):
    """K = 4 on the loop, seeds 0-4: a single GaussianMixture start ends in a poor local
    minimum (normalised MSE about 0.51) for seeds 1-4; the best of 3 short starts, continued,
    escapes it for some seeds and is never much worse (the best short start need not be the
    best once continued). Measured on an AVX-512 machine: 0.515 -> 0.348 and 0.513 -> 0.488
    for seeds 1 and 2, held-out RMSE 96 -> 82 mm/s for the better minimum; with the pinned
    code paths (emds_lab.numerics): 0.515 -> 0.368 and 0.519 -> 0.370 for seeds 1 and 3,
    seed 2 0.5139 -> 0.5155."""
    X, V, g = loop_train
    one = [SEDS(n_components=4, random_state=s, n_init=1).fit(X, V, g).loss_ for s in range(5)]
    best = [SEDS(n_components=4, random_state=s, n_init=3).fit(X, V, g).loss_ for s in range(5)]
    assert all(b <= 1.01 * o for b, o in zip(best, one)), (one, best)
    assert np.mean(one) - np.mean(best) > 0.03, (one, best)


def test_n_init_is_checked(loop_train):
    X, V, g = loop_train
    with pytest.raises(ValueError, match="n_init"):
        SEDS(n_components=2, n_init=0).fit(X, V, g)


@pytest.mark.parametrize("bad", [0, -5, 2.5, "x", True])
def test_max_iter_is_checked(loop_train, bad):
    """A count that is not an integer >= 1 is refused by name, not run with 1 iteration."""
    X, V, g = loop_train
    with pytest.raises(ValueError, match=r"max_iter must be an integer >= 1, got"):
        SEDS(n_components=2, max_iter=bad).fit(X, V, g)

