"""GP-MDS on the handwriting-like shapes: the 2-D complex target form, the rollout guard,
artifacts written before the complex form."""

import json

import numpy as np
import pytest

from emds_lab.learning import (
    GPMDS,
    StableLinearDS,
    converges,
    load_model,
    save_model,
    stack_demonstrations,
)
from emds_lab.learning import convergence as convergence_module
from emds_lab.learning.gp import IncrementalGP
from emds_lab.learning.gpmds import rescue
from emds_lab.learning.synthetic import handwriting_demonstrations


def _rmse(P, V):
    return float(np.sqrt(np.mean(np.sum((P - V) ** 2, axis=1))))


@pytest.fixture(scope="module")
def loop():
    """The loop shape in metres: linear OD fitted on demonstrations 0-3, 4-6 held out."""
    demos = handwriting_demonstrations("loop", np.random.default_rng(0), unit=1e-3)
    X, V, g = stack_demonstrations(demos[:4])
    return demos, (X, V, g), stack_demonstrations(demos[4:]), StableLinearDS().fit(X, V, g)


def test_complex_form_learns_the_loop_where_unwrapped_angles_fail(loop):
    """The loop turns the velocity a full circle against f: the unwrapped angle targets
    pick up spurious turns (measured -9.6..10.8 rad) and the angle form makes the held-out
    error worse; the complex form (p, q) has no branch to get wrong. Fixed hyper-parameters,
    no validation: this checks what the reshaping can represent."""
    demos, (X, V, g), (Xt, Vt, _), od = loop
    fixed = dict(length_scale=0.1 * np.sqrt(np.mean(np.sum((X - od.attractor) ** 2, axis=1))),
                 signal_std=1.0, noise_std=0.3, validate=False)
    od_err = _rmse(od.predict(Xt), Vt)
    err = {form: _rmse(GPMDS(od, target_form=form, **fixed).fit(X, V, g).predict(Xt), Vt)
           for form in ("complex", "angle")}
    assert err["complex"] < 0.6 * od_err, (err, od_err)  # measured 0.36 x
    assert err["angle"] > 1.5 * err["complex"], (err, od_err)  # measured 1.2 x od_err


def _converged_fraction(model, demos) -> float:
    """Fraction of 200 random starts (another seed than the guard's) in the doubled box
    within 1 % of the extent from the attractor after 10 times the longest demonstration."""
    pos = np.concatenate([d.pos for d in demos])
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    X0 = 0.5 * (lo + hi) + np.random.default_rng(7).uniform(-1, 1, (200, 2)) * (hi - lo)
    dt = float(np.mean(np.diff(demos[0].t)))
    return converges(model, X0, dt, attractor=model.od.attractor,
                     tolerance=0.01 * np.max(hi - lo),
                     max_steps=int(10 * max(d.t[-1] for d in demos) / dt)).fraction


def test_kept_maps_let_every_random_start_converge(loop):
    """Default GP-MDS: whatever the validation keeps, every random start converges."""
    demos, (X, V, g), _, od = loop
    model = GPMDS(od).fit(X, V, g)
    assert _converged_fraction(model, demos) == 1.0, model.validation_


@pytest.mark.slow
def test_a_weaker_guard_keeps_a_map_that_traps_starts(loop, monkeypatch):
    """The previous test can fail: with the former guard (16 random starts, every candidate
    tried, the identity ball never grown, no starts round the zeros of 1 + p + i q, no
    cut of the map's zeros) a loop-following map is kept and some starts circulate
    forever."""
    demos, (X, V, g), _, od = loop
    monkeypatch.setattr(GPMDS, "_zero_starts", lambda self, X: np.empty((0, 2)))
    monkeypatch.setattr(convergence_module, "GUARD_STARTS", 16)
    monkeypatch.setattr(rescue, "_GUARD_TRIES", 4)
    monkeypatch.setattr(rescue, "_IDENTITY_LADDER", (rescue.IDENTITY_FRACTION,))
    # the sparse map of the hyper-parameters the former validation chose
    model = GPMDS(od, support="sparse", cut_width=0.0, length_scale=0.011945207142952843,
                  signal_std=2.4447545051872557, noise_std=0.6583116088407603).fit(X, V, g)
    assert model.n_support_ > 0, model.validation_
    assert _converged_fraction(model, demos) < 1.0  # measured 0.98


class _PlainOD:
    """The same original dynamics, not a LearnedOD: the guard freezes nothing for it."""

    def __init__(self, od):
        self._od, self.dim, self.attractor = od, od.dim, od.attractor

    def __call__(self, X):
        return self._od(X)


@pytest.mark.parametrize("fixed", [True, False], ids=["trapping_map", "default_fit"])
def test_guard_freezing_converged_starts_changes_no_verdict(loop, fixed):
    """The guard stops integrating a start once it is within the identity radius of the
    attractor (where the field is the OD's, whose balls round the attractor are
    invariant; see ``_rollout_miss``). Its verdict and the farthest miss are those of
    integrating every start to the end: on a map that traps starts (fixed
    hyper-parameters, no validation; measured miss 0.04 m) and on the default fit."""
    demos, (X, V, g), _, od = loop
    kw = (dict(length_scale=0.1 * np.sqrt(np.mean(np.sum((X - od.attractor) ** 2, axis=1))),
               signal_std=1.0, noise_std=0.3, validate=False) if fixed else {})
    model = GPMDS(od, **kw).fit(X, V, g)
    if fixed:  # not validated: never guarded, so no rescue
        assert model.rescue_ is None and "rescue" not in model.validation_
    frozen = model._rollout_miss(X, V, g)
    model.od = _PlainOD(od)
    full = model._rollout_miss(X, V, g)
    assert frozen == pytest.approx(full, rel=1e-9, abs=0.0)
    if fixed:
        assert full > 0.0


def test_stuck_needs_every_far_start_too_slow_to_arrive():
    stuck = convergence_module._stuck
    P = np.array([[1.0, 0.0], [0.0, 0.5], [0.001, 0.0]])  # the last one has arrived
    dist = np.linalg.norm(P, axis=1)
    still = P + [[0.01, 0.0], [0.0, 0.01], [0.0, 0.0]]  # moved 0.01 in a duration
    assert stuck(P, still, dist, 0.01, 8) == 1.0  # 9 x 0.01 cannot cover 0.49 or 0.99
    assert stuck(P, still, dist, 0.01, 60) is None  # with 61 durations left it could
    moving = still.copy()
    moving[1] = [0.0, 0.7]  # one far start moved 0.2: integrate on
    assert stuck(P, moving, dist, 0.01, 8) is None
    assert stuck(P[2:], still[2:], dist[2:], 0.01, 8) is None  # none far: not stuck


@pytest.mark.parametrize("case", ["loop_sparse", "snake_sparse"])
def test_guard_stopping_at_stuck_starts_changes_no_verdict(loop, case, monkeypatch):
    """The guard stops once every start still out is too slow to arrive (``_stuck``). On
    maps whose starts are trapped, that gives the verdict and, to 1 %, the miss of the full
    horizon, and the early stop does happen."""
    if case == "loop_sparse":
        _, (X, V, g), _, od = loop
        L = np.sqrt(np.mean(np.sum((X - od.attractor) ** 2, axis=1)))
        model = GPMDS(od, length_scale=0.1 * L, signal_std=1.0, noise_std=0.3, validate=False,
                      support="sparse").fit(X, V, g)
    else:
        from pathlib import Path

        from emds_lab.learning.lasa import lasa_demonstrations

        from .test_lasa import SNAKE_SPARSE

        demos = lasa_demonstrations("Snake", unit=1e-3)
        X, V, g = stack_demonstrations(demos[:4])
        od = load_model(Path(__file__).parent / "data" / "snake_seds.json")
        model = GPMDS(od, validate=False, **SNAKE_SPARSE).fit(X, V, g)
    calls = []
    real = convergence_module._stuck

    def spy(*a):
        out = real(*a)
        calls.append(out)
        return out

    monkeypatch.setattr(convergence_module, "_stuck", spy)
    early = model._rollout_miss(X, V, g)
    assert calls and calls[-1] is not None  # it stopped early
    monkeypatch.setattr(convergence_module, "_stuck", lambda *a: None)
    full = model._rollout_miss(X, V, g)
    assert full > 0.0 and early == pytest.approx(full, rel=0.01)


def test_artifact_without_target_form_loads_as_the_angle_form(loop, tmp_path):
    """Artifacts written before the complex form hold angle-form GPs: read them as such."""
    _, (X, V, g), (Xt, _, _), od = loop
    model = GPMDS(od, length_scale=0.01, signal_std=1.0, noise_std=0.3, validate=False,
                  target_form="angle").fit(X, V, g)
    path = save_model(tmp_path / "m", model)
    doc = json.loads(path.read_text())

    def strip(node):
        if isinstance(node, dict):
            node.pop("target_form", None)
            for v in node.values():
                strip(v)

    strip(doc)
    assert "target_form" not in json.dumps(doc)
    path.write_text(json.dumps(doc))
    back = load_model(path)
    assert back.target_form == "angle"
    np.testing.assert_array_equal(back.predict(Xt), model.predict(Xt))


def test_predict_one_equals_predict():
    rng = np.random.default_rng(0)
    gp = IncrementalGP(0.3, 1.2, 0.1, 2, 2)
    for _ in range(40):
        gp.add(rng.normal(size=2), rng.normal(size=2))
    Q = rng.normal(size=(30, 2))
    np.testing.assert_allclose(np.array([gp.predict_one(q) for q in Q]), gp.predict(Q),
                               rtol=0, atol=1e-12)
