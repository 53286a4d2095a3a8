"""SEDS on a handwriting-like shape: several initialisations of the final fit."""

import numpy as np
import pytest

from emds_lab.learning import SEDS, stack_demonstrations
from emds_lab.learning import seds as seds_module
from emds_lab.learning._od_base import sampling_step
from emds_lab.learning.synthetic import handwriting_demonstrations


@pytest.fixture(scope="module")
def loop_train():
    demos = handwriting_demonstrations("loop", np.random.default_rng(0), unit=1e-3)
    return stack_demonstrations(demos[:4])


def _rollout_score(model, X, V, g):
    """SEDS's score of a fit, in its standardised units, from the fitted model's field."""
    L, T, xs = model.length_scale_, model.time_scale_, model.attractor_
    h = sampling_step(X, V, g) / T
    return seds_module._rollout_score(lambda Z: model.predict(Z * L + xs) * T / L,
                                      (X - xs) / L, g, h)


def test_best_of_several_initialisations_follows_the_demonstrations_more_closely(loop_train):
    """K = 4 on the loop, seeds 0-4: the first of the 3 starts is the whole fit of one
    start, so the kept fit's rollouts never follow the training demonstrations less closely;
    measured: seed 2's other start scores 103 against 145 (the others keep the first)."""
    X, V, g = loop_train
    one = [SEDS(n_components=4, random_state=s, n_init=1).fit(X, V, g) for s in range(5)]
    best = [SEDS(n_components=4, random_state=s, n_init=3).fit(X, V, g) for s in range(5)]
    s1 = [_rollout_score(m, X, V, g) for m in one]
    s3 = [_rollout_score(m, X, V, g) for m in best]
    assert all(b <= o * (1 + 1e-9) for b, o in zip(s3, s1)), (s1, s3)
    assert np.mean(s1) - np.mean(s3) > 0.05 * np.mean(s1), (s1, s3)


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

