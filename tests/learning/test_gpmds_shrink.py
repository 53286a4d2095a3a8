"""GP-MDS maps with zeros of 1 + p + i q: cut near the segments of q = 0, p < -1 that join
the zeros before the guard sees them (the default), or tried at full strength and, refused,
shrunk toward the OD as a whole until the zeros are gone (``cut_width=0``, and when the cut
map is refused too). On the benchmark's loop (development draws) the full-strength map
follows the self-crossing and traps starts beside a zero inside the loop; cut or shrunk it
is kept."""

from pathlib import Path

import numpy as np
import pytest

from emds_lab.learning import GPMDS, converges, load_model, save_model, stack_demonstrations
from emds_lab.learning.gp import IncrementalGP
from emds_lab.learning.gpmds import rescue, zeros
from emds_lab.learning.metrics import dtw_distance, relative_velocity_error, reproduce
from emds_lab.learning.synthetic import handwriting_demonstrations

from .helpers import scenario_seds
from .test_gpmds_heldout import _converged_fraction

DEV_SEED = 208  # a development draw of the benchmark's loop (never a reported one)


def _rmse(P, V):
    return float(np.sqrt(np.mean(np.sum((P - V) ** 2, axis=1))))


@pytest.fixture(scope="module")
def loop_fit():
    """SEDS from one start (``n_init=1``) with the contraction margin ``0.3 / T`` (T the
    demonstrations' time scale) on the loop: the fit this scenario was found on, whose
    GP-MDS map has zeros (the default SEDS gives another map)."""
    demos = handwriting_demonstrations("loop", np.random.default_rng(DEV_SEED), unit=1e-3)
    X, V, g = stack_demonstrations(demos[:4])
    return demos, (X, V, g), scenario_seds(X, V, g, n_init=1)


def _rescued(od, X, V, g, ladder=True, **kw):
    """GP-MDS with the guards and rescues only: the held-out rollout check (of
    :mod:`emds_lab.learning.gpmds.acceptance`, which refuses this draw's candidates: one
    held-out rollout of each arrives late) off, and with ``ladder=False`` no identity ball
    grown, so that a map refused by the guard is shrunk."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(GPMDS, "_rollout_verdict", lambda self, *a: None)
        if not ladder:
            mp.setattr(rescue, "_IDENTITY_LADDER", (rescue.IDENTITY_FRACTION,))
        return GPMDS(od, **kw).fit(X, V, g)


@pytest.fixture(scope="module")
def loop_shrunk(loop_fit):
    demos, (X, V, g), od = loop_fit
    return demos, (X, V, g), od, _rescued(od, X, V, g, ladder=False, cut_width=0.0)


@pytest.fixture(scope="module")
def loop_cut(loop_fit):
    demos, (X, V, g), od = loop_fit
    return demos, (X, V, g), od, _rescued(od, X, V, g)


def _dtw(f, demos):
    return np.mean([dtw_distance(r, d.pos) for r, d in zip(reproduce(f, demos), demos)])


def test_scaling_the_targets_scales_the_mean_and_keeps_the_variance():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(40, 2))
    Y = rng.normal(size=(40, 2))
    Q = rng.normal(size=(25, 2))
    gp = IncrementalGP.from_points(X, Y, 0.7, 1.3, 0.2)
    mean, std = gp.predict(Q, return_std=True)
    gp.scale_targets(0.3)
    mean_s, std_s = gp.predict(Q, return_std=True)
    np.testing.assert_allclose(mean_s, 0.3 * mean, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(std_s, std)
    ref = IncrementalGP.from_points(X, 0.3 * Y, 0.7, 1.3, 0.2)  # built on the scaled targets
    np.testing.assert_allclose(mean_s, ref.predict(Q), rtol=1e-10, atol=1e-14)


def test_a_loop_map_refused_for_its_zeros_is_kept_shrunk(loop_shrunk):
    """Full strength: starts trapped inside the loop, refused. Shrunk: kept, with no zero
    left, every random start (another seed than the guard's) converging, a lower held-out
    error and a DTW no worse than SEDS's (measured: cut 12 %, DTW 0.97 x SEDS's)."""
    demos, (X, V, g), od, gp = loop_shrunk
    scale = gp.validation_["output_scale"]
    assert gp.validation_["chosen"] != "od" and gp.n_support_ > 0, gp.validation_
    assert 0.0 < scale < 1.0, gp.validation_
    assert gp.rescue_ == gp.validation_["rescue"] == "shrink"
    assert any("identity radius" in r and "did not all converge" in r
               for r in gp.validation_["rejected"]), gp.validation_["rejected"]
    assert gp._zero_starts(X).size == 0
    assert _converged_fraction(gp, demos) == 1.0
    Xt, Vt, _ = stack_demonstrations(demos[4:])
    assert _rmse(gp.predict(Xt), Vt) < 0.95 * _rmse(od.predict(Xt), Vt)

    assert _dtw(gp.predict, demos[4:]) <= _dtw(od.predict, demos[4:])


def test_a_loop_map_with_zeros_is_cut_before_the_guard_and_kept(loop_cut, loop_shrunk):
    """The default: the map has zeros (with ``cut_width=0`` its full-strength form traps
    starts inside the loop and is refused, see above), so it is cut near the segments of
    q = 0, p < -1 before the guard sees it, and kept at the first guard (nothing
    rejected) with no zero left, every random start (another seed than the guard's)
    converging and a DTW no worse than SEDS's; it cuts SEDS's held-out error by more than
    30 % and more than the shrunk map (measured: 46 % and 12 %)."""
    demos, (X, V, g), od, gp = loop_cut
    cut = gp.validation_["cut"]
    assert gp.validation_["chosen"] != "od" and gp.validation_["output_scale"] == 1.0
    assert 0.0 < cut["floor"] < 1.0 and cut["n_points"] == len(gp.cut_points_) > 0, cut
    assert "rejected" not in gp.validation_, gp.validation_["rejected"]
    assert gp.rescue_ == gp.validation_["rescue"] == "cut"
    assert gp._zero_starts(X).size == 0
    assert _converged_fraction(gp, demos) == 1.0
    Xt, Vt, _ = stack_demonstrations(demos[4:])
    err = _rmse(gp.predict(Xt), Vt)
    assert err < 0.7 * _rmse(od.predict(Xt), Vt)
    assert err < 0.8 * _rmse(loop_shrunk[3].predict(Xt), Vt)
    assert _dtw(gp.predict, demos[4:]) <= _dtw(od.predict, demos[4:])


def test_the_cut_halves_its_floor_while_the_grid_sees_a_zero(loop_cut):
    """Cut from a floor far too high (0.95, at which zeros are left), the floor is halved
    until the grid sees no zero, and no further: the floor before the last halving left
    one. (Found on this draw: the cut's a rises off the crossings, and a zero a third of
    a cell from the nearest one survived the first floor.)"""
    demos, (X, V, g), od, gp = loop_cut
    kept = (gp.cut_points_, gp.cut_floor_, gp.cut_sigma_)
    try:
        gp._set_cut(np.empty((0, 2)), 1.0, 1.0)  # the map uncut, as the fit cuts it
        floor = gp._cut(X, 0.95)
        lowered = round(np.log2(0.95 / floor))
        assert floor == pytest.approx(0.95 / 2**lowered) and lowered >= 1
        assert lowered <= zeros._CUT_LOWERINGS
        assert gp._zero_starts(X).size == 0
        gp._set_cut(gp.cut_points_, 2.0 * floor, gp.cut_sigma_)
        assert gp._zero_starts(X).size > 0
    finally:
        gp._set_cut(*kept)
    assert gp._zero_starts(X).size == 0


def test_the_cut_keeps_q_and_scales_p_to_the_floor_on_the_cut(loop_cut):
    """a(x) is the floor on the cut's points and 1 far from them (the map at full strength
    there); q keeps its sign everywhere (a > 0), so a zero could only sit where q = 0, and
    there p a > -1 (the floor is 0.9 / max(-p) on the grid's crossings; measured at the
    points themselves: p a >= -0.9002)."""
    demos, (X, V, g), od, gp = loop_cut
    floor, C = gp.cut_floor_, gp.cut_points_
    np.testing.assert_allclose(gp._cut_factor(C), floor, rtol=1e-12)
    far = C + 30.0 * gp.cut_sigma_
    far = far[np.min(np.linalg.norm(far[:, None] - C[None], axis=2), axis=1) > 8 * gp.cut_sigma_]
    assert far.size and np.all(gp._cut_factor(far) > 1.0 - 1e-12)
    full = gp.gp_.predict_mean(gp._gp_inputs(C))
    np.testing.assert_allclose(gp._outputs(C), floor * full, rtol=1e-12)
    assert np.all(floor * full[:, 0] > -0.95)


def test_a_cut_map_reloads_bit_identical(loop_cut, tmp_path):
    demos, (X, V, g), od, gp = loop_cut
    back = load_model(save_model(tmp_path / "cut", gp))
    Xt = stack_demonstrations(demos[4:])[0]
    np.testing.assert_array_equal(back.predict(Xt), gp.predict(Xt))
    np.testing.assert_array_equal(back.cut_points_, gp.cut_points_)
    assert back.validation_["cut"] == gp.validation_["cut"]


def test_the_zero_free_scale_is_where_the_zeros_go(loop_shrunk):
    """A zero of index +1 (the kind that traps) at full strength and just above the
    zero-free scale (1.02 and 1.1 times it), none just below (0.95 and 0.9 times)."""
    demos, (X, V, g), od, gp = loop_shrunk
    scale = gp.validation_["output_scale"]
    assert gp._zero_free_scale(X) == 1.0  # shrunk: no zero left
    gp._shrink(1.0 / scale)  # back to full strength
    current = 1.0
    try:
        free = gp._zero_free_scale(X)
        np.testing.assert_allclose(free, scale / rescue._ZERO_MARGIN, rtol=1e-9)
        for f, has_zero in ((1.0 / free, True), (1.1, True), (1.02, True), (0.95, False),
                            (0.9, False)):
            gp._shrink(f * free / current)
            current = f * free
            assert (gp._zero_starts(X).size > 0) == has_zero, f
    finally:
        gp._shrink(scale / current)


def test_held_out_error_is_convex_in_the_shrink(loop_shrunk):
    """The field is affine in the factor (outside the identity blend and the kappa clamp),
    so the held-out error is convex in it and below the OD's wherever the full map's is:
    checked on demonstrations 4-6 at 11 factors of the full-strength map."""
    demos, (X, V, g), od, gp = loop_shrunk
    Xt, Vt, _ = stack_demonstrations(demos[4:])
    scale = gp.validation_["output_scale"]
    before = gp.predict(Xt)
    gp._shrink(1.0 / scale)
    errs, current = [], 1.0
    try:
        for a in np.linspace(0.0, 1.0, 11)[::-1]:
            if a == 0.0:
                errs.append(relative_velocity_error(od.predict, Xt, Vt))
                break
            gp._shrink(a / current)
            current = a
            errs.append(relative_velocity_error(gp.predict, Xt, Vt))
    finally:
        gp._shrink(scale / current)
    errs = np.array(errs[::-1])  # factors 0, 0.1, ..., 1
    assert np.all(np.diff(errs, 2) > -1e-3 * errs[0]), errs
    assert errs[-1] < errs[0] and np.all(errs[1:] < errs[0]), errs
    np.testing.assert_allclose(gp.predict(Xt), before, rtol=1e-9, atol=1e-15)


def test_a_shrunk_map_reloads_bit_identical(loop_shrunk, tmp_path):
    demos, (X, V, g), od, gp = loop_shrunk
    back = load_model(save_model(tmp_path / "shrunk", gp))
    Xt = stack_demonstrations(demos[4:])[0]
    np.testing.assert_array_equal(back.predict(Xt), gp.predict(Xt))
    assert back.validation_["output_scale"] == gp.validation_["output_scale"]


def test_a_map_with_a_zero_is_cut_even_where_the_guard_would_keep_it():
    """S-curve development draw 204, linear OD: the full-strength map has a zero of index
    +1 outside the identity ball, yet every start of the guard converges (with
    ``cut_width=0`` it is kept at full strength, zero and all). By default it is cut
    first: kept with no zero left, still well below the OD's held-out error (measured:
    the cut map cuts it by 68 %, the full-strength one by 72 %)."""
    from emds_lab.learning import StableLinearDS

    demos = handwriting_demonstrations("s_curve", np.random.default_rng(204), unit=1e-3)
    X, V, g = stack_demonstrations(demos[:4])
    Xt, Vt, _ = stack_demonstrations(demos[4:])
    od = StableLinearDS().fit(X, V, g)
    full = GPMDS(od, cut_width=0.0).fit(X, V, g)
    assert full.validation_["output_scale"] == 1.0 and "cut" not in full.validation_
    assert full._zero_starts(X).size > 0  # kept with its zero
    gp = GPMDS(od).fit(X, V, g)
    assert "cut" in gp.validation_ and "rejected" not in gp.validation_, gp.validation_
    assert gp._zero_starts(X).size == 0
    od_err = _rmse(od.predict(Xt), Vt)
    assert _rmse(gp.predict(Xt), Vt) < 0.5 * od_err


@pytest.fixture(scope="module")
def loop_104():
    """Loop draw 104, where a trap beside a close pair of zeros of 1 + p + i q, 1.6 identity
    radii from the attractor, was stepped over by coarse RK4 steps (26 of 100 random starts
    stopped 4.6 mm from the attractor), with the stored SEDS fit it was found on
    (``data/loop104_seds``: SEDS with the contraction margin ``0.3 / T`` on demonstrations
    0-3, stored with that margin as a number, so that the fold refits of the validation
    use it too; the default's fit has no trap)."""
    demos = handwriting_demonstrations("loop", np.random.default_rng(104), unit=1e-3)
    X, V, g = stack_demonstrations(demos[:4])
    return demos, (X, V, g), load_model(Path(__file__).parent / "data" / "loop104_seds.json")


def _bench_converged(gp, demos) -> float:
    """The benchmark's check: 100 random starts (box doubled, seed 1), explicit Euler at
    60 Hz for at most 30,000 steps, within 1 % of the extent."""
    P = np.vstack([d.pos for d in demos])
    lo, hi = P.min(axis=0), P.max(axis=0)
    X0 = 0.5 * (lo + hi) + (2 * np.random.default_rng(1).uniform(0, 1, (100, 2)) - 1) * (hi - lo)
    return converges(gp, X0, 1.0 / 60.0, attractor=gp.od.attractor,
                     tolerance=0.01 * np.max(hi - lo), max_steps=30_000, method="euler",
                     stop_early=max(d.t[-1] for d in demos)).fraction


@pytest.mark.slow
def test_the_map_kept_on_the_trap_draw_passes_the_benchmarks_euler_check(loop_104):
    """Guarded with explicit Euler at the demonstrations' step, the map kept on this draw
    lets every random start of the benchmark's check converge."""
    demos, (X, V, g), od = loop_104
    gp = GPMDS(od).fit(X, V, g)
    assert gp.validation_["chosen"] != "od", gp.validation_
    assert _bench_converged(gp, demos) == 1.0


@pytest.mark.parametrize("which", ["loop_cut", "loop_shrunk"])
def test_the_rescue_that_kept_the_map_round_trips_through_an_artifact(which, request, tmp_path):
    """``rescue_`` names the step of ``RESCUES`` that made the map pass; saved and loaded
    it is the same, and an artifact naming an unknown rescue is one clear error."""
    from emds_lab.learning import ArtifactError, load_artifact, save_artifact
    from emds_lab.learning.gpmds import RESCUES

    gp = request.getfixturevalue(which)[3]
    assert gp.rescue_ in [r.name for r in RESCUES]
    save_model(tmp_path / "gp", gp)
    assert load_model(tmp_path / "gp").rescue_ == gp.rescue_
    kind, params, arrays = load_artifact(tmp_path / "gp")
    assert params["rescue"] == gp.rescue_
    save_artifact(tmp_path / "bad", kind, {**params, "rescue": "guess"}, arrays)
    with pytest.raises(ArtifactError, match="'rescue' = 'guess', expected null or one of"):
        load_model(tmp_path / "bad")
