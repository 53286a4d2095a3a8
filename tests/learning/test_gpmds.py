import numpy as np
import pytest
from scipy.spatial import cKDTree
from sklearn.exceptions import NotFittedError
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from emds_lab.ds import EMDS, ConstantActivation, LinearDS, rollout
from emds_lab.learning import (
    GPMDS,
    SEDS,
    CurvedDS,
    dtw_distance,
    load_model,
    make_demonstrations,
    relative_velocity_error,
    save_model,
    stack_demonstrations,
)

from .helpers import WRONG_OD, circle_starts


@pytest.fixture(scope="module")
def gpmds(train_xy):
    X, Xdot, groups = train_xy
    # validate=False: the mechanics of the map (the held-out check is tested elsewhere)
    return GPMDS(WRONG_OD, length_scale=0.1, signal_std=1.0, noise_std=0.1, speed_threshold=0.1,
                 angle_threshold=0.1, validate=False, support="sparse").fit(
        X, Xdot, groups)


def test_reduces_velocity_error_of_a_wrong_od(gpmds, train_xy, split_demos):
    X, Xdot, _ = train_xy
    before = relative_velocity_error(WRONG_OD, X, Xdot)
    after = relative_velocity_error(gpmds.predict, X, Xdot)
    assert before > 0.7  # the OD is badly wrong (measured 0.80)
    assert after < before / 15  # measured 0.026: a factor of about 30
    assert gpmds.n_support_ < 0.7 * X.shape[0]  # sparse: measured 498 of 808
    # Reproductions from the training starts follow the demonstrations.
    for demo in split_demos[0][:3]:
        traj = rollout(lambda _t, x: gpmds.predict(x[None])[0], demo.pos[0], 0.04, len(demo) - 1)
        wrong = rollout(lambda _t, x: WRONG_OD(x), demo.pos[0], 0.04, len(demo) - 1)
        assert dtw_distance(traj, demo.pos) < 0.25 * dtw_distance(wrong, demo.pos)


def test_locally_active_far_from_data(gpmds):
    """|M - I| (spectral norm) far from the support points, in length scales."""
    rng = np.random.default_rng(0)
    P = rng.uniform(-4, 4, (20000, 2))
    dist = cKDTree(gpmds.support_).query(P)[0]
    dev = np.linalg.norm(gpmds.modulation().matrix(P, 1.0) - np.eye(2), ord=2, axis=(1, 2))
    ls = gpmds.length_scale
    # Measured max deviation: 0.26 at >= 2 ls, 0.02 at >= 3 ls, 5e-4 at >= 4 ls, 0 at >= 5 ls.
    assert dev[dist >= 4 * ls].max() < 1e-2
    assert dev[dist >= 6 * ls].max() < 1e-6  # Gaussian decay: measured 2.5e-8
    assert dev[dist < ls].max() > 0.1  # and it is active near the data
    # The analytic bound holds: |GP outputs| <= influence_bound, and in the 2-D complex form
    # |M - I| = |p + i q| <= sqrt(2) influence_bound (where the kappa clamp is not hit).
    bound = gpmds.influence_bound(P)
    assert np.all(np.abs(gpmds.gp_.predict(P / gpmds.input_scale_)).max(axis=1) <= bound + 1e-12)
    far = bound < 0.5
    assert np.all(dev[far] <= np.sqrt(2.0) * bound[far] + 1e-12)


def test_stays_full_rank_with_extreme_demonstrations():
    rng = np.random.default_rng(1)
    od = LinearDS(np.eye(2), np.zeros(2))
    X = rng.uniform(-1, 1, (300, 2))
    # Demonstrations 50x faster, or nearly stopped, or reversed.
    scale = rng.choice([50.0, 0.001, -1.0], 300)
    Xdot = scale[:, None] * od(X)
    m = GPMDS(od, length_scale=0.3, noise_std=0.01, validate=False).fit(X, Xdot)
    P = rng.uniform(-2, 2, (5000, 2))
    for h in (0.0, 0.3, 1.0):
        M = m.modulation().matrix(P, h)
        sv = np.linalg.svd(M, compute_uv=False)
        assert np.all(np.linalg.det(M) > 0)
        assert sv.min() >= 1 + m.kappa_min - 1e-12 and sv.max() <= 1 + m.kappa_max + 1e-12
    assert np.abs(m.speed(P)).max() > 1  # the clamp was needed


def test_gp_posterior_equals_a_batch_gp_on_the_support(gpmds):
    k = (ConstantKernel(gpmds.signal_std_**2, "fixed") * RBF(gpmds.length_scale_, "fixed")
         + WhiteKernel(gpmds.noise_std_**2, "fixed"))
    ref = GaussianProcessRegressor(k, optimizer=None).fit(gpmds.support_, gpmds.gp_.Y_)
    P = np.random.default_rng(2).uniform(-1.2, 1.2, (500, 2))
    np.testing.assert_allclose(gpmds.gp_.predict(P / gpmds.input_scale_), ref.predict(P),
                               atol=1e-8)
    # the map's rotation and speed are those of 1 + p + i q (2-D complex form)
    p, q = ref.predict(P).T
    np.testing.assert_allclose(gpmds.rotation(P), np.arctan2(q, 1.0 + p), atol=1e-8)
    np.testing.assert_allclose(gpmds.speed(P), np.hypot(1.0 + p, q) - 1.0, atol=1e-8)


def test_partial_fit_is_incremental(split_demos):
    train = split_demos[0]
    X, Xdot, groups = stack_demonstrations(train)
    first = groups < 4
    fixed = dict(length_scale=0.1, signal_std=1.0, noise_std=0.1, min_speed=1e-3, validate=False,
                 support="sparse")  # partial_fit selects sparsely: compare with the same
    full = GPMDS(WRONG_OD, **fixed).fit(X, Xdot, groups)
    inc = GPMDS(WRONG_OD, **fixed).fit(X[first], Xdot[first], groups[first])
    n_first, L_first = inc.n_support_, inc.gp_.L_.copy()
    inc.partial_fit(X[~first], Xdot[~first], groups[~first])
    assert inc.n_seen_ == X.shape[0] and inc.n_support_ > n_first
    # The earlier support set and its Cholesky rows are kept as they were.
    np.testing.assert_array_equal(inc.gp_.L_[:n_first, :n_first], L_first)
    # Adding demonstrations one after the other gives exactly the model fitted on all.
    np.testing.assert_array_equal(inc.support_, full.support_)
    P = np.random.default_rng(3).uniform(-1, 1, (100, 2))
    np.testing.assert_array_equal(inc.predict(P), full.predict(P))


def test_plugs_into_emds_like_a_programmed_map(gpmds):
    P = np.random.default_rng(4).uniform(-1, 1, (50, 2))
    emds = gpmds.as_emds(ConstantActivation(0.0))
    np.testing.assert_allclose(emds.velocity(P, [0.3]), WRONG_OD(P), atol=1e-15)
    emds1 = EMDS(WRONG_OD, gpmds.modulation(), ConstantActivation(1.0))
    np.testing.assert_array_equal(emds1.velocity(P, [0.3]), gpmds.predict(P))
    np.testing.assert_allclose(emds1.velocity(np.zeros(2), [0.3]), 0.0)  # equilibrium kept


def test_artifact_reload_is_bit_identical_with_nested_od(gpmds, train_xy, tmp_path):
    P = np.random.default_rng(5).uniform(-1, 1, (300, 2))
    back = load_model(save_model(tmp_path / "gp", gpmds), "gp_mds")
    assert isinstance(back.od, LinearDS) and back.n_support_ == gpmds.n_support_
    assert np.array_equal(back.predict(P), gpmds.predict(P))
    X, Xdot, groups = train_xy
    seds = SEDS(n_components=2, max_iter=20).fit(X, Xdot, groups)
    m = GPMDS(seds).fit(X[:200], Xdot[:200])
    back = load_model(save_model(tmp_path / "gp2", m))
    assert isinstance(back.od, SEDS)
    assert np.array_equal(back.predict(P), m.predict(P))


def test_relative_to_attractor_moves_with_the_od(train_xy):
    X, Xdot, groups = train_xy
    od = LinearDS(np.diag([1.0, 2.0]), np.zeros(2))
    m = GPMDS(od, relative_to_attractor=True).fit(X, Xdot, groups)
    P = np.random.default_rng(6).uniform(-1, 1, (50, 2))
    v0 = m.predict(P)
    od.attractor = np.array([3.0, 1.0])
    np.testing.assert_allclose(m.predict(P + [3.0, 1.0]), v0, atol=1e-12)


def test_three_dimensional_gpmds():
    truth = CurvedDS(np.zeros(3), curl=1.5)
    demos = make_demonstrations(truth, circle_starts(6, dim=3), 0.05, 60)
    X, Xdot, groups = stack_demonstrations(demos)
    od = LinearDS(np.eye(3), np.zeros(3))
    # the truth turns the OD's field by an angle that depends on |x| only: the rotation
    # vector form ("angle") carries that from one demonstration to its neighbours
    m = GPMDS(od, length_scale=0.2, speed_threshold=0.1, angle_threshold=0.1,
              target_form="angle").fit(X, Xdot, groups)
    before = relative_velocity_error(od, X, Xdot)
    after = relative_velocity_error(m.predict, X, Xdot)
    assert m.rotation(X[:5]).shape == (5, 3) and m.speed(X[:5]).shape == (5,)
    assert after < before / 10, (before, after)  # measured 0.52 -> 0.021 (38 of 366 points)
    far = np.array([[5.0, 5.0, 5.0], [-4.0, 0.0, 4.0]])
    np.testing.assert_allclose(m.modulation().matrix(far, 1.0), np.tile(np.eye(3), (2, 1, 1)),
                               atol=1e-9)


def test_input_errors():
    m = GPMDS(WRONG_OD)
    with pytest.raises(NotFittedError, match="not fitted"):
        m.rotation(np.zeros((1, 2)))
    X3 = np.outer(np.arange(6.0), [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"shape \(n, 2\)"):
        m.fit(X3, X3)
    with pytest.raises(ValueError, match="kappa_min"):
        GPMDS(WRONG_OD, kappa_min=-1.0).fit(X3[:, :2], X3[:, :2])


@pytest.mark.parametrize("form", ["angle", "complex"])
def test_partial_fit_puts_new_angles_on_the_model_branch(form):
    """A new demonstration rotating by 3.25 rad (raw atan2: -3.03) must not fight the model
    (angle form: put on the model's branch; complex form: no branch at all). Without the
    guards (``validate=False``): a map that turns the field by 3 rad sends rollouts from the
    demonstration's start away from the attractor, and the guard refuses it."""
    od = LinearDS(np.eye(2), np.zeros(2))
    X1 = np.column_stack([np.linspace(0.5, 1.0, 30), np.zeros(30)])
    X2 = X1 + [0.0, 0.02]

    def rotated(X, a):
        c, s = np.cos(a), np.sin(a)
        F = od(X)
        return np.column_stack([c * F[:, 0] - s * F[:, 1], s * F[:, 0] + c * F[:, 1]])

    m = GPMDS(od, length_scale=0.2, target_form=form, validate=False).fit(X1, rotated(X1, 3.0))
    m.partial_fit(X2, rotated(X2, 3.25))
    # The two nearly coincident demonstrations are blended on the same branch (between
    # 3.0 and 3.25); on different branches the GP would average 3.0 and -3.03 to about 0.
    rot = m.rotation(X2[5:-5])
    if form == "complex":  # atan2 of 1 + p + i q: the angle modulo 2 pi
        rot = np.mod(rot, 2.0 * np.pi)
    assert np.all((rot > 2.95) & (rot < 3.3)), rot


def test_a_marginal_likelihood_choice_at_its_bound_is_not_warned_about():
    """Targets that vary faster than the search's shortest length scale (0.02 L) drive the
    marginal likelihood to that bound. scikit-learn warns there; GP-MDS does not, since the
    choice is only candidate 0 of its validation, and it returns the bound."""
    import warnings

    from sklearn.exceptions import ConvergenceWarning

    rng = np.random.default_rng(2)
    X = rng.uniform(-1.0, 1.0, (300, 2))
    Y = np.column_stack([np.sin(80 * X[:, 0]), np.cos(80 * X[:, 1])])
    model = GPMDS(LinearDS(np.eye(2), np.zeros(2)))
    model.n_features_in_ = 2
    with warnings.catch_warnings(record=True) as inside:
        warnings.simplefilter("always")
        ls, _, _ = model._marginal_likelihood(X, Y, np.ones(len(X), bool), 1.0)
    assert ls == pytest.approx(0.02, rel=1e-3)
    assert not [w for w in inside if issubclass(w.category, ConvergenceWarning)]
    with warnings.catch_warnings(record=True) as outside:  # the same search, scikit-learn's
        warnings.simplefilter("always")
        GaussianProcessRegressor(ConstantKernel(1.0, (1e-2, 1e2)) * RBF(0.3, (0.02, 3.0))
                                 + WhiteKernel(1e-2, (1e-4, 1.0))).fit(X, Y)
    assert [w for w in outside if issubclass(w.category, ConvergenceWarning)]
