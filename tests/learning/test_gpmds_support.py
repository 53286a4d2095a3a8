"""GP-MDS's dense support and the held-out grid over length scale and noise."""

import numpy as np
import pytest

from emds_lab.learning import GPMDS, load_model, relative_velocity_error, save_model
from emds_lab.learning.gp import IncrementalGP
from emds_lab.learning.gpmds import support
from emds_lab.learning.gpmds.hyperparameters import _GRID, _NOISE_RATIOS
from emds_lab.learning.gpmds.support import _DENSE_STRIDE

from .helpers import WRONG_OD


def test_from_points_is_the_gp_built_one_point_at_a_time():
    rng = np.random.default_rng(0)
    X, Y = rng.uniform(-1, 1, (60, 2)), rng.normal(size=(60, 2))
    batch = IncrementalGP.from_points(X, Y, 0.3, 1.2, 0.1)
    one = IncrementalGP(0.3, 1.2, 0.1, 2, 2)
    for x, y in zip(X, Y):
        assert one.add(x, y, update_alpha=False)
    one.update_alpha()
    np.testing.assert_allclose(batch.L_, one.L_, atol=1e-12)
    np.testing.assert_allclose(batch.alpha_, one.alpha_, rtol=1e-9, atol=1e-9)
    P = rng.uniform(-1.5, 1.5, (50, 2))
    np.testing.assert_allclose(batch.predict(P), one.predict(P), atol=1e-10)
    # it still grows one point at a time afterwards
    batch.add(np.zeros(2), np.ones(2))
    one.add(np.zeros(2), np.ones(2))
    np.testing.assert_allclose(batch.predict(P), one.predict(P), atol=1e-10)
    # duplicates without noise cannot be factorised at once: added one by one, skipped
    dup = IncrementalGP.from_points(np.vstack([X[:5], X[:5]]), np.vstack([Y[:5], Y[:5]]),
                                    0.3, 1.0, 0.0)
    assert dup.n_support == 5


def test_predict_follows_every_change_of_the_support_set():
    """predict caches the scaled support points: the cache must not outlive a change."""
    rng = np.random.default_rng(1)
    X, Y = rng.uniform(-1, 1, (40, 2)), rng.normal(size=(40, 2))
    P = rng.uniform(-1.5, 1.5, (30, 2))

    def fresh(n, length_scale=0.3):
        return IncrementalGP.from_points(X[:n], Y[:n], length_scale, 1.2, 0.1)

    gp = fresh(10)
    np.testing.assert_allclose(gp.predict(P), gp.kernel(P, gp.X_) @ gp.alpha_, atol=1e-12)
    for n in range(10, 40):  # past the first buffer growth (16, 32)
        gp.predict(P)
        gp.add(X[n], Y[n])
    np.testing.assert_allclose(gp.predict(P), fresh(40).predict(P), atol=1e-9)
    gp.length_scale = 0.5  # not done by the library, but must not give stale results
    gp2 = IncrementalGP.from_points(X, Y, 0.5, 1.2, 0.1)
    gp.alpha_, gp._L = gp2.alpha_, gp2._L
    np.testing.assert_allclose(gp.predict(P), gp2.predict(P), atol=1e-12)


def test_dense_support_is_every_second_valid_point(train_xy, monkeypatch):
    X, Xdot, groups = train_xy
    fixed = dict(length_scale=0.1, signal_std=1.0, noise_std=0.1, validate=False)
    dense = GPMDS(WRONG_OD, **fixed).fit(X, Xdot, groups)
    valid = np.linalg.norm(WRONG_OD(X), axis=1) > dense.min_speed_
    valid &= np.linalg.norm(Xdot, axis=1) > dense.min_speed_
    np.testing.assert_array_equal(dense.support_, X[np.flatnonzero(valid)[::_DENSE_STRIDE]])
    assert dense.n_seen_ == len(X)
    capped = GPMDS(WRONG_OD, max_support=100, **fixed).fit(X, Xdot, groups)
    assert capped.n_support_ == 100
    assert set(map(tuple, capped.support_)) <= set(map(tuple, dense.support_))
    assert GPMDS(WRONG_OD, max_support=0, **fixed).fit(X, Xdot, groups).n_support_ == 0
    # without max_support the dense support stops at _DENSE_MAX points, evenly spaced
    monkeypatch.setattr(support, "_DENSE_MAX", 150)
    assert GPMDS(WRONG_OD, **fixed).fit(X, Xdot, groups).n_support_ == 150
    monkeypatch.undo()
    # the greedy selection is still there, and keeps fewer points on this easy field
    sparse = GPMDS(WRONG_OD, support="sparse", **fixed).fit(X, Xdot, groups)
    assert 0 < sparse.n_support_ < dense.n_support_
    for m in (dense, sparse):
        assert relative_velocity_error(m.predict, X, Xdot) < 0.1 * relative_velocity_error(
            WRONG_OD, X, Xdot)


def test_the_chosen_candidate_has_the_lowest_held_out_error(train_xy):
    X, Xdot, groups = train_xy
    m = GPMDS(WRONG_OD).fit(X, Xdot, groups)
    v = m.validation_
    cands = v["candidates"]
    # the marginal-likelihood choice and the grid of length scales times noise ratios
    assert len(cands) == 1 + len(_GRID) * len(_NOISE_RATIOS)
    L, sig = m.data_length_scale_, cands[0]["signal_std"]
    grid = {(round(c["length_scale"] / L, 9), round(c["noise_std"] / sig, 9)) for c in cands[1:]}
    assert grid == {(f, r) for f in _GRID for r in _NOISE_RATIOS}
    errs = [c["velocity_error"] for c in cands]
    assert v["chosen"] == int(np.argmin(errs)) and errs[v["chosen"]] < v["od_velocity_error"]
    best = cands[v["chosen"]]
    assert (m.length_scale_, m.noise_std_) == (best["length_scale"], best["noise_std"])
    # dense support: the scored model is the model used (velocity_error = dense one)
    assert all(c["velocity_error"] == c["dense_velocity_error"] for c in cands)


def test_sparse_support_scores_the_sparse_model_of_the_best_dense_candidates(train_xy):
    X, Xdot, groups = train_xy
    m = GPMDS(WRONG_OD, support="sparse").fit(X, Xdot, groups)
    cands = m.validation_["candidates"]
    scored = [i for i, c in enumerate(cands) if c["velocity_error"] is not None]
    dense_order = np.argsort([c["dense_velocity_error"] for c in cands])
    assert scored and sorted(scored) == sorted(dense_order[:len(scored)].tolist())
    assert m.validation_["chosen"] in scored


def test_a_given_noise_or_length_scale_is_not_searched(train_xy):
    X, Xdot, groups = train_xy
    m = GPMDS(WRONG_OD, noise_std=0.05).fit(X, Xdot, groups)
    assert {c["noise_std"] for c in m.validation_["candidates"]} == {0.05}
    assert len(m.validation_["candidates"]) == 1 + len(_GRID)
    m = GPMDS(WRONG_OD, length_scale=0.2, noise_std=0.05).fit(X, Xdot, groups)
    assert len(m.validation_["candidates"]) == 1


def test_bad_support_is_named():
    with pytest.raises(ValueError, match="support must be 'dense' or 'sparse', got 'all'"):
        GPMDS(WRONG_OD, support="all").fit(np.ones((5, 2)), np.ones((5, 2)))


def test_dense_artifacts_reload_bit_identical_and_old_ones_load_as_sparse(train_xy, tmp_path):
    X, Xdot, groups = train_xy
    m = GPMDS(WRONG_OD, validate=False).fit(X, Xdot, groups)
    path = save_model(tmp_path / "gp", m)
    back = load_model(path)
    assert back.support == "dense"
    P = np.random.default_rng(4).uniform(-1, 1, (200, 2))
    np.testing.assert_array_equal(back.predict(P), m.predict(P))
    kind, params, arrays = m.get_state()
    del params["support"]  # an artifact written before the dense support
    assert GPMDS.from_state(WRONG_OD, params, arrays).support == "sparse"
