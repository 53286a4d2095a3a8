"""Issue 12: unit invariance, auto hyper-parameters, never worse than the OD, local
stability by default, SEDS numerics, consistent angle branches, scikit-learn estimators."""

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils import estimator_checks as ec

from emds_lab.ds import LinearDS
from emds_lab.learning import (
    GPMDS,
    SEDS,
    StableLinearDS,
    converges,
    fit_activation_from_samples,
    relative_velocity_error,
    reshaping_targets,
    stack_demonstrations,
)
from emds_lab.learning.synthetic import handwriting_demonstrations


@pytest.fixture(scope="module")
def s_curve():
    """4 training and 3 held-out demonstrations of the S-curve, in mm and in m."""
    out = {}
    for unit, scale in (("mm", 1.0), ("m", 1e-3)):
        demos = handwriting_demonstrations("s_curve", np.random.default_rng(0), unit=scale)
        out[unit] = (stack_demonstrations(demos[:4]), stack_demonstrations(demos[4:]))
    return out


def _rel(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


@pytest.mark.parametrize("make", [
    lambda: StableLinearDS(),
    lambda: SEDS(n_components=3, max_iter=200),
])
def test_ods_are_unit_invariant(make, s_curve):
    (Xmm, Vmm, g), (Tmm, _, _) = s_curve["mm"]
    (Xm, Vm, _), (Tm, _, _) = s_curve["m"]
    a = make().fit(Xmm, Vmm, g)
    b = make().fit(Xm, Vm, g)
    assert _rel(a.predict(Tmm) * 1e-3, b.predict(Tm)) < 1e-9  # measured 1e-14 (SEDS)
    assert a.margin_ == pytest.approx(b.margin_, rel=1e-12)


def test_gpmds_and_hs_are_unit_invariant(s_curve):
    (Xmm, Vmm, g), (Tmm, _, _) = s_curve["mm"]
    (Xm, Vm, _), (Tm, _, _) = s_curve["m"]
    # A deliberately poor OD so the reshaping has something to do.
    fits = [GPMDS(LinearDS(np.eye(2), np.zeros(2)), validate=False).fit(X, V, g)
            for X, V in ((Xmm, Vmm), (Xm, Vm))]
    assert fits[0].n_support_ > 0 and fits[0].n_support_ == fits[1].n_support_
    assert fits[0].length_scale_ * 1e-3 == pytest.approx(fits[1].length_scale_, rel=1e-3)
    assert _rel(fits[0].predict(Tmm) * 1e-3, fits[1].predict(Tm)) < 0.01
    rng = np.random.default_rng(0)
    S = rng.uniform(0, 1, 60)
    H = np.clip(1.5 - 2.5 * S + rng.normal(0, 0.02, 60), 0, 1)
    a, b = fit_activation_from_samples(S, H), fit_activation_from_samples(S * 1000, H)
    q = np.linspace(0, 1, 50)
    assert np.max(np.abs(a(q[:, None]) - b(q[:, None] * 1000))) < 0.01


def test_gpmds_auto_is_never_worse_than_its_od_and_records_choices(s_curve):
    (X, V, g), (Xt, Vt, _) = s_curve["m"]
    for od in (StableLinearDS().fit(X, V, g), SEDS(n_components=3, max_iter=200).fit(X, V, g)):
        gp = GPMDS(od).fit(X, V, g)
        assert relative_velocity_error(gp.predict, X, V) <= relative_velocity_error(od, X, V)
        v = gp.fitted_values()
        assert v["length_scale_fitted"] > 0 and v["validation"]["od_velocity_error"] > 0
        if v["validation"]["chosen"] != "od":
            best = v["validation"]["candidates"][v["validation"]["chosen"]]
            assert best["velocity_error"] < v["validation"]["od_velocity_error"]


def test_local_stability_by_default_on_many_random_data_sets():
    """GP-MDS fitted on random rotated/scaled demonstrations, for h in {0, 0.5, 1}:

    - at the attractor (inside the identity ball) the Jacobian's eigenvalues (finite
      differences) have negative real parts;
    - along the demonstrations outside the ball, twice its radius away and more, where the
      learned map acts at full strength: M(x, h) is full rank with det M > 0 (the
      modulation never reverses or stops the flow), the Jacobian of M f is finite, h = 0
      gives the OD's velocity, and h = 1 reproduces the demonstrated velocity (within 5 %)
      where the OD alone is far off (the map is not the identity there).
    """
    worst = -np.inf
    for seed in range(12):
        rng = np.random.default_rng(seed)
        od = LinearDS(np.diag(rng.uniform(0.5, 2.0, 2)), np.zeros(2))
        phi, kappa = rng.uniform(-3.0, 3.0), rng.uniform(-0.5, 3.0)
        c, s = np.cos(phi), np.sin(phi)
        R = (1 + kappa) * np.array([[c, -s], [s, c]])
        X = np.concatenate([np.outer(np.linspace(1, 0.0, 40), rng.normal(size=2))
                            for _ in range(3)])
        V = od(X) @ R.T
        gp = GPMDS(od, validate=False).fit(X, V, np.repeat([0, 1, 2], 40))
        assert gp.n_support_ > 0 and gp.identity_radius_ > 0
        emds = gp.as_emds()
        eps = 1e-4 * gp.identity_radius_
        for h in (0.0, 0.5, 1.0):
            J = np.column_stack([(emds.velocity_at_h(eps * e, h) - emds.velocity_at_h(-eps * e, h))
                                 / (2 * eps) for e in np.eye(2)])
            worst = max(worst, np.linalg.eigvals(J).real.max())
        outside = np.linalg.norm(X - od.attractor, axis=1) > 2 * gp.identity_radius_
        P, Vd = X[outside], V[outside]
        assert P.shape[0] > 90, (seed, P.shape)  # most of the demonstrations
        for h in (0.5, 1.0):
            M = emds.modulation.matrix(P, h, od.attractor)
            assert np.all(np.linalg.det(M) > 0), (seed, h)
            step = 1e-6
            JM = np.stack([(emds.velocity_at_h(P + step * e, h)
                            - emds.velocity_at_h(P - step * e, h)) / (2 * step)
                           for e in np.eye(2)], axis=-1)
            assert np.all(np.isfinite(JM)), (seed, h)
        assert np.array_equal(emds.velocity_at_h(P, 0.0), od(P))
        rel = np.linalg.norm(emds.velocity_at_h(P, 1.0) - Vd, axis=1) / np.linalg.norm(Vd, axis=1)
        rel_od = np.linalg.norm(od(P) - Vd, axis=1) / np.linalg.norm(Vd, axis=1)
        assert rel.max() < 0.05 and np.median(rel_od) > 0.3, (seed, rel.max(),
                                                              np.median(rel_od))
    assert worst < 0


@pytest.mark.parametrize("K", [1, 3, 5, 8])
def test_seds_any_k_no_exception_and_bounded_rates(K, s_curve):
    (X, V, g), _ = s_curve["m"]
    # duplicated points make singular covariances likely without regularisation
    Xd, Vd, gd = np.repeat(X[::20], 3, axis=0), np.repeat(V[::20], 3, axis=0), np.repeat(g[::20], 3)
    for args in ((X, V, g), (Xd, Vd, gd)):
        m = SEDS(n_components=K, max_iter=100).fit(*args)
        assert np.all(np.isfinite(m.A_))
        assert np.all(np.linalg.norm(m.A_, axis=(1, 2)) <= 1.5 * m.rate_cap_)
        assert m.margin_ == pytest.approx(0.15 / m.time_scale_)


def test_angle_targets_share_one_branch_across_demonstrations():
    """Two demonstrations whose raw first targets straddle +-pi end on one branch."""
    phi = np.r_[np.linspace(3.10, 2.6, 20), np.linspace(-3.10, -3.6, 20) + 0.0]
    F = np.tile([1.0, 0.0], (40, 1))
    V = np.column_stack([np.cos(phi), np.sin(phi)])
    tg = reshaping_targets(F, V, np.repeat([0, 1], 20))
    assert abs(tg.rotation[0] - tg.rotation[20]) < 0.2  # not a full turn apart


@pytest.mark.parametrize("make", [StableLinearDS, lambda: SEDS(n_components=2, max_iter=50)])
def test_sklearn_estimator_contract(make, s_curve):
    """The check_estimator checks that apply to a position -> velocity (n, d) regressor
    fitted with fit(X, y, groups=None). The others assume 1-D y or arbitrary n_features
    tasks (classification, sample weights, pickling; check_dont_overwrite_parameters and
    check_estimators_overwrite_params fit with a 1-D y) and do not apply: the same
    properties are checked below with (n, d) velocities."""
    est = make()
    name = type(est).__name__
    for check in (ec.check_no_attributes_set_in_init, ec.check_get_params_invariance,
                  ec.check_set_params, ec.check_parameters_default_constructible,
                  ec.check_estimator_repr):
        try:
            check(name, est)
        except TypeError:  # older signature without the name
            check(est)
    (X, V, g), _ = s_curve["m"]
    with pytest.raises(NotFittedError):
        clone(est).predict(X)
    before = {k: repr(v) for k, v in est.get_params().items()}
    fitted = clone(est).fit(X, V, g)
    assert fitted.n_features_in_ == 2 and clone(fitted).get_params() == est.get_params()
    assert {k: repr(v) for k, v in fitted.get_params().items()} == before  # not overwritten
    assert not any(k.endswith("_") for k in vars(clone(est)))
    np.testing.assert_array_equal(fitted.predict(X), clone(est).fit(X, V, g).predict(X))


def test_gpmds_clone_and_unfitted_od_error(s_curve):
    (X, V, g), _ = s_curve["m"]
    with pytest.raises(NotFittedError, match="original dynamics SEDS is not fitted"):
        GPMDS(SEDS()).fit(X, V, g)
    gp = GPMDS(StableLinearDS().fit(X, V, g), length_scale=0.01)
    assert clone(gp).get_params()["length_scale"] == 0.01


@pytest.mark.parametrize("bad, match", [
    (lambda X: X.T, "transposed"),
    (lambda X: X + 1j, "complex"),
    (lambda X: np.where(np.arange(len(X))[:, None] == 3, np.nan, X), "row 3 holds NaN"),
    (lambda X: np.where(np.arange(len(X))[:, None] == 5, 1e300, X),
     r"\[5, 0\] = 1e\+300: values beyond 1e\+150 overflow"),
])
def test_learners_validate_inputs_naming_the_argument(bad, match, s_curve):
    (X, V, g), _ = s_curve["m"]
    for est in (StableLinearDS(), SEDS(n_components=1), GPMDS(LinearDS(np.eye(2), np.zeros(2)))):
        with pytest.raises(ValueError, match=match):
            est.fit(bad(X), bad(V))
    with pytest.raises(ValueError, match="motionless"):
        StableLinearDS().fit(X, np.zeros_like(V))


def test_seds_rollouts_at_the_demonstrations_step_stay_bounded_and_arrive(s_curve):
    (X, V, g), _ = s_curve["m"]
    demos = handwriting_demonstrations("s_curve", np.random.default_rng(0), unit=1e-3)
    dt = float(np.mean(np.diff(demos[0].t)))
    m = SEDS().fit(X, V, g)
    assert m.rate_cap_ <= 0.5 / dt * 1.01  # the cap follows the sampling step
    rng = np.random.default_rng(3)
    P = rng.uniform(-0.2, 0.1, (50, 2))
    start = np.linalg.norm(P - m.attractor, axis=1)
    report = converges(m, P, dt, attractor=m.attractor, tolerance=1e-3 * start.max(),
                       max_steps=int(20 * demos[0].t[-1] / dt))  # RK4 at the demos' step
    assert np.all(report.farthest <= start + 1e-9)  # |z| never grows
    assert report.all, report.final.max()
