"""``emds-lab-bench fit``: the fit-time changes of rounds 15, 16 and 17 against what they
replaced.

- ``kernel`` (round 17): SEDS's 2-D loss and gradient compiled
  (:func:`emds_lab.learning._seds_kernel.objective_2d`) against round 16's numpy code
  (:func:`_numpy_objective_2d`): ``per_call`` (CPU microseconds at n = 150, K = 3 and
  n = 800, K = 4, the least of 5 runs of 200 calls), ``seds_fit`` per shape (5
  alternations, the least CPU time of each; the chosen K, held-out errors per K, loss and
  the largest difference of the two fits' predictions at the held-out demonstrations'
  points, relative to the largest velocity: the two losses differ in the last bits, so
  the optimiser's paths part); ``gpmds_fit`` per shape: GP-MDS on that SEDS with its GP
  means compiled (:meth:`emds_lab.learning.gp.IncrementalGP.predict_mean`) against
  numpy's ``predict`` (5 alternations; the same support set, how the map was kept, the
  largest difference of predictions as above); and ``first_call_s``: the first call of
  the loss in a fresh process, 3 processes (numba's start-up and the load of the compiled
  code from its disk cache, paid once per process);
- ``optimiser`` (round 16): the whole SEDS fit per shape with its L-BFGS-B driver
  (:func:`emds_lab.learning._lbfgsb.minimize_lbfgsb`) against ``scipy.optimize.minimize``
  (5 alternations, the smallest CPU time of each), ``speedup``, ``same_model`` (equal
  parameters, held-out errors per K, loss and iteration count) and, from one more fit
  with each, ``overhead_us_per_evaluation``: the CPU time in the optimiser but not in the
  loss, per loss evaluation (``evaluations``);
- ``mixture`` (round 15, as are the rest): SEDS's initialisations
  (:func:`emds_lab.learning._gmm.gaussian_mixture`) against scikit-learn's
  ``GaussianMixture`` on the inputs SEDS gives them (the standardised ``[z; xdot]`` of
  the learning benchmark's shapes, seed 0, in m: the 150 points of a selection fold and
  all 800), K = 1..6: CPU microseconds per call (medians of alternations), ``speedup``
  and ``identical`` (weights, means and covariances equal to the last bit);
- ``seds_fit``: the whole SEDS fit per shape with either mixture (3 alternations, the
  smallest CPU time of each), ``speedup`` and ``same_model`` (as in ``optimiser``);
- ``guard``: the rollout guard of the kept GP-MDS map per shape, freezing starts within
  the identity radius (round 15) against within ``min(identity radius, 1 % of the
  data's extent)`` (round 14, :func:`previous_frozen_radius`), 3 alternations: CPU
  seconds, ``speedup`` and both verdicts (the farthest miss, 0 when every start converged);
- ``gpmds_fit``: GP-MDS on that SEDS with round 15's guard order (a map with zeros of
  ``1 + p + i q`` is cut before the guard sees it) against round 14's
  (:func:`_previous_fit_first_accepted`: guarded at full strength first, cut only if
  refused), 3 alternations: CPU seconds, ``speedup``, ``same_model`` (same support set,
  predictions equal to 1e-12 of the largest velocity) and how each was kept;
- ``zeros_kept_before`` (not with ``quick``): what cutting before the guard changed on the
  development draws (seeds 200-209) whose map round 14's order kept at full strength
  with a zero (:data:`ZERO_DRAWS`): the cut of the OD's held-out velocity error (fraction)
  and the DTW of rollouts from the held-out starts over the OD's, with ``cut_width=0``
  (round 14's order for these maps: guarded at full strength, kept) and by default (cut
  first), and the zeros of index +1 left in each kept map.

Process CPU time, one BLAS thread; the two versions alternate in one process, because the
shared machine's speed moves by up to 1.5x between runs minutes apart.
"""

from __future__ import annotations

import contextlib
import time

import numpy as np
from threadpoolctl import threadpool_limits

from emds_lab.learning import gpmds as gm
from emds_lab.learning import seds as seds_module
from emds_lab.learning._gmm import gaussian_mixture


def _sklearn_mixture(X, n_components, reg_covar, seed):
    """``gaussian_mixture``'s contract through scikit-learn's ``GaussianMixture``."""
    from sklearn.mixture import GaussianMixture

    gm_ = GaussianMixture(n_components, covariance_type="full", reg_covar=reg_covar,
                          random_state=seed).fit(X)
    return gm_.weights_, gm_.means_, gm_.covariances_


@contextlib.contextmanager
def _swapped(owner, name: str, value):
    """Within the block ``owner.name`` is ``value`` (then restored)."""
    now = getattr(owner, name)
    setattr(owner, name, value)
    try:
        yield
    finally:
        setattr(owner, name, now)


def _numpy_objective_2d(theta, Z, Y, K: int, margin: float, scale: float, rate_cap: float):
    """SEDS's 2-D loss and gradient of round 16 (commit c4a3d94, ``seds._objective_2d``),
    verbatim but for its signature (that of :func:`emds_lab.learning._seds_kernel.objective_2d`):
    numpy on (K, n) arrays."""
    lay = seds_module._Layout(K, 2)
    _lse = seds_module._lse
    w = theta[lay.slices["w"]]
    mu = theta[lay.slices["mu"]].reshape(K, 2)
    Cp = theta[lay.slices["C"]].reshape(K, 3)  # tril order: (0, 0), (1, 0), (1, 1)
    l00, l01, l10, l11 = theta[lay.slices["L"]].reshape(K, 4).T
    s = theta[lay.slices["S"]]
    a, b, c = np.exp(Cp[:, 0]), Cp[:, 1], np.exp(Cp[:, 2])
    ia, ic = 1.0 / a, 1.0 / c
    sym01 = -(l00 * l10 + l01 * l11)
    A00, A01 = -(l00 * l00 + l01 * l01 + margin), sym01 - s
    A10, A11 = sym01 + s, -(l10 * l10 + l11 * l11 + margin)
    z0, z1 = Z[:, 0], Z[:, 1]
    U0 = (z0[None, :] - mu[:, :1]) * ia[:, None]  # (K, n)
    U1 = (z1[None, :] - mu[:, 1:] - b[:, None] * U0) * ic[:, None]
    logpi = w - _lse(w)
    l = (logpi - Cp[:, 0] - Cp[:, 2] - np.log(2 * np.pi))[:, None] - 0.5 * (U0 * U0 + U1 * U1)
    e = np.exp(l - l.max(axis=0))
    g = e / e.sum(axis=0)  # responsibilities (K, n)
    AZ0 = A00[:, None] * z0 + A01[:, None] * z1  # A_k z_n
    AZ1 = A10[:, None] * z0 + A11[:, None] * z1
    R0 = (g * AZ0).sum(axis=0) - Y[:, 0]
    R1 = (g * AZ1).sum(axis=0) - Y[:, 1]
    J = scale * float(R0 @ R0 + R1 @ R1)
    norms = np.sqrt(A00 * A00 + A01 * A01 + A10 * A10 + A11 * A11)
    excess = np.maximum(norms - rate_cap, 0.0) / rate_cap
    J += float((excess**2).sum())
    dg = (2.0 * scale) * (AZ0 * R0 + AZ1 * R1)
    dl = g * (dg - (g * dg).sum(axis=0))
    gw = dl.sum(axis=1)
    dU0, dU1 = dl * U0, dl * U1
    s0, s1 = dU0.sum(axis=1), dU1.sum(axis=1)
    M00 = (dU0 * U0).sum(axis=1) - gw  # sum_n dl u u^T - gw I
    M10 = (dU1 * U0).sum(axis=1)
    M11 = (dU1 * U1).sum(axis=1) - gw
    gR0, gR1 = (2.0 * scale) * (g * R0), (2.0 * scale) * (g * R1)
    pen = 2.0 * excess / (rate_cap * np.maximum(norms, 1e-300))
    G00, G01 = gR0 @ z0 + pen * A00, gR0 @ z1 + pen * A01  # dJ/dA_k
    G10, G11 = gR1 @ z0 + pen * A10, gR1 @ z1 + pen * A11
    H00, H01, H11 = 2.0 * G00, G01 + G10, 2.0 * G11  # G + G^T
    grad = np.empty_like(theta)
    grad[lay.slices["w"]] = gw
    g_mu = grad[lay.slices["mu"]].reshape(K, 2)  # views: the columns of each block
    g_mu[:, 0], g_mu[:, 1] = s0 * ia - b * s1 * ia * ic, s1 * ic
    g_C = grad[lay.slices["C"]].reshape(K, 3)
    g_C[:, 0] = (M00 * ia - b * M10 * ia * ic) * a  # log-diagonal chain rule
    g_C[:, 1], g_C[:, 2] = M10 * ic, M11 * ic * c
    g_L = grad[lay.slices["L"]].reshape(K, 4)
    g_L[:, 0], g_L[:, 1] = -(H00 * l00 + H01 * l10), -(H00 * l01 + H01 * l11)
    g_L[:, 2], g_L[:, 3] = -(H01 * l00 + H11 * l10), -(H01 * l01 + H11 * l11)
    grad[lay.slices["S"]] = G10 - G01
    return J, grad


def numpy_loss():
    """Within the block SEDS's 2-D loss is round 16's numpy code."""
    return _swapped(seds_module, "objective_2d", _numpy_objective_2d)


def numpy_gp_mean():
    """Within the block GP-MDS's GP means are numpy's ``predict`` (round 16)."""
    from emds_lab.learning.gp import IncrementalGP

    return _swapped(IncrementalGP, "predict_mean", IncrementalGP.predict)


def sklearn_mixture():
    """Within the block SEDS starts from scikit-learn's ``GaussianMixture``."""
    return _swapped(seds_module, "gaussian_mixture", _sklearn_mixture)


def _scipy_lbfgsb(fun, x0, args, bounds, maxiter, ftol):
    """``minimize_lbfgsb``'s contract through ``scipy.optimize.minimize``."""
    from scipy.optimize import minimize

    return minimize(fun, x0, args=args, jac=True, method="L-BFGS-B", bounds=bounds,
                    options={"maxiter": maxiter, "ftol": ftol})


def scipy_minimize():
    """Within the block SEDS optimises with ``scipy.optimize.minimize`` (round 15)."""
    return _swapped(seds_module, "minimize_lbfgsb", _scipy_lbfgsb)


def _previous_fit_first_accepted(self, ranked, hp_ml, X, V, F, Y, valid, groups) -> None:
    """``GPMDS._fit_first_accepted`` of round 14 (commit 5e85506), verbatim: every
    candidate is put through the guard at full strength first, and cut only if refused."""
    reasons = []
    first_radius = self.identity_radius_
    ladder = [f * self.data_length_scale_ for f in gm._IDENTITY_LADDER] \
        if gm._is_auto(self.identity_radius) else []

    def guard(where) -> float | None:
        """0 if the current map passes; else the rollouts' miss (None: training error)."""
        err = gm.relative_velocity_error(self.predict, X, V)
        if not err < od_err:
            reasons.append(f"{where}: training error {err:.4g} >= the OD's {od_err:.4g}")
            return None
        miss = self._rollout_miss(X, V, groups)
        if miss:
            reasons.append(f"{where}: rollouts from random starts did not all converge "
                           f"(the farthest ended {miss:.4g} from the attractor)")
            gm.log.info("GP-MDS: %s", reasons[-1])
        return miss

    def accept(index, scale) -> None:
        self.validation_.update(chosen=index, identity_radius=self.identity_radius_,
                                output_scale=scale)
        if reasons:
            self.validation_["rejected"] = reasons

    for index, hp in ranked[:gm._GUARD_TRIES]:
        self.length_scale_, self.signal_std_, self.noise_std_ = hp
        self._build(X, V, F, Y, valid, groups, hp)
        if not (self.validate and self.n_support_):
            self.validation_["chosen"] = index if self.validate else None
            return
        od_err = gm.relative_velocity_error(self.od, X, V)
        radius = first_radius
        while radius is not None:
            self.identity_radius_ = radius
            miss = guard(f"candidate {index}, identity radius {radius:.4g}")
            if miss == 0.0:
                return accept(index, 1.0)
            if miss is None:
                break  # a larger ball only brings the field closer to the OD's
            # the blend (r to 2 r) must pass the farthest end by halfway: a cycle that far
            # out is broken (LASA's S shape, 0.26 L: 0.2 L); one round the whole shape
            # is not (the benchmark's loop, 0.76 L), and is not tried
            radius = next((r for r in ladder if r > radius and 1.5 * r >= miss), None)
        # a map whose 1 + p + i q has zeros, shrunk toward the OD until it has none
        # (targets, so the GP mean M - I, times the factor): no zero, no sink beside one
        # and no cycle round one. Outside the identity ball's blend and the kappa clamp
        # the field is affine in the factor and its error convex: a map that beat the
        # OD held out at full strength still does.
        self.identity_radius_ = first_radius
        factor = gm._ZERO_MARGIN * self._zero_free_scale(X)
        if factor < gm._ZERO_MARGIN:
            if self.cut_width > 0:
                self._cut(X, factor)
                if guard(f"candidate {index}, cut to {factor:.3g} within "
                         f"{float(self.cut_width):g} length scales") == 0.0:
                    self.validation_["cut"] = {"floor": factor,
                                               "width": float(self.cut_width),
                                               "n_points": len(self.cut_points_)}
                    return accept(index, 1.0)
                self._set_cut(np.empty((0, 2)), 1.0, 1.0)
            self._shrink(factor)
            if guard(f"candidate {index}, shrunk to {factor:.3g}") == 0.0:
                return accept(index, factor)
    self.identity_radius_ = first_radius
    hp = ranked[0][1] if ranked else hp_ml
    self.length_scale_, self.signal_std_, self.noise_std_ = hp
    self._build(X, V, F, Y, valid, groups, hp, max_support=0)
    self.validation_["chosen"] = "od"
    if reasons:
        self.validation_["rejected"] = reasons
    gm.log.info("GP-MDS: no candidate accepted: no reshaping (the OD itself)")


def previous_guard_order():
    """Within the block GP-MDS tries maps at full strength before cutting them (round 14)."""
    return _swapped(gm.GPMDS, "_fit_first_accepted", _previous_fit_first_accepted)


def _previous_frozen_radius(self, extent: float) -> float:
    """``GPMDS._frozen_radius`` of round 14: only starts already within the guard's 1 %."""
    if isinstance(self.od, (gm.SEDS, gm.StableLinearDS)):
        return min(self.identity_radius_, 0.01 * extent)
    return 0.0


def previous_frozen_radius():
    """Within the block the rollout guard freezes starts as in round 14."""
    return _swapped(gm.GPMDS, "_frozen_radius", _previous_frozen_radius)


def _demos(shape: str):
    from emds_lab.learning.demonstrations import stack_demonstrations
    from emds_lab.learning.synthetic import handwriting_demonstrations

    demos = handwriting_demonstrations(shape, np.random.default_rng(0), unit=1e-3)
    return stack_demonstrations(demos[:4]), np.vstack([d.pos for d in demos[4:]])


def _mixture_inputs(shape: str) -> np.ndarray:
    """The standardised ``[z; xdot]`` SEDS fits its mixtures to (see ``seds``)."""
    from emds_lab.learning._od_base import attractor_from, data_scales, standardise

    (X, V, g), _ = _demos(shape)
    Z = X - attractor_from(None, X, g)
    Ls, T = data_scales(Z, V)
    return np.hstack([standardise(Z, Ls), standardise(V, Ls / T)])


def _mixture_figures(shapes, quick: bool) -> dict:
    out = {}
    rounds = 2 if quick else 7
    for shape in shapes:
        full = _mixture_inputs(shape)
        for n in ((150,) if quick else (150, len(full))):
            Zy = full[:: max(1, len(full) // n)][:n]
            for K in ((2, 4) if quick else range(1, 7)):
                ours, theirs = gaussian_mixture(Zy, K, 1e-6, 7), _sklearn_mixture(Zy, K, 1e-6, 7)
                times: dict[str, list[float]] = {"now": [], "sklearn": []}
                for _ in range(rounds):
                    for label, fn in (("now", gaussian_mixture), ("sklearn", _sklearn_mixture)):
                        c0 = time.process_time()
                        for seed in range(5):
                            fn(Zy, K, 1e-6, seed)
                        times[label].append((time.process_time() - c0) / 5)
                now, sk = np.median(times["now"]), np.median(times["sklearn"])
                out[f"{shape}_n{n}_K{K}"] = {
                    "now_us": now * 1e6, "sklearn_us": sk * 1e6, "speedup": sk / now,
                    "identical": all(np.array_equal(a, b) for a, b in zip(ours, theirs))}
    speedups = [v["speedup"] for v in out.values()]
    return {"cases": out, "median_speedup": float(np.median(speedups)),
            "all_identical": all(v["identical"] for v in out.values())}


def _same(a, b, P) -> bool:
    pa, pb = a.predict(P), b.predict(P)
    return bool(np.array_equal(a.support_, b.support_)
                and float(np.max(np.abs(pa - pb))) <= 1e-12 * np.max(np.abs(pa)))


def _kept(model) -> str:
    v = model.validation_
    if v.get("chosen") == "od":
        return "od"
    if "cut" in v:
        return "cut"
    return "shrunk" if v.get("output_scale", 1.0) < 1.0 else "full"


def _same_seds(a, b) -> bool:
    return bool(all(np.array_equal(getattr(a, k), getattr(b, k))
                    for k in ("priors_", "means_", "covariances_", "A_"))
                and a.cv_errors_ == b.cv_errors_ and (a.loss_, a.n_iter_) == (b.loss_, b.n_iter_))


def _alternate(fit, previous, rounds: int) -> tuple[dict, dict]:
    """``fit()`` with the code of now and within ``previous()``, alternately, ``rounds``
    times each: ``({"now": s, "previous": s}, {"now": result, "previous": result})``, the
    least CPU time of each and its last result."""
    times: dict[str, list[float]] = {"now": [], "previous": []}
    results = {}
    for _ in range(rounds):
        for label in ("now", "previous"):
            with previous() if label == "previous" else contextlib.nullcontext():
                c0 = time.process_time()
                results[label] = fit()
                times[label].append(time.process_time() - c0)
    return {k: min(v) for k, v in times.items()}, results


def _driver_overhead(fit) -> tuple[float, int]:
    """``(microseconds per loss evaluation spent in the optimiser but not in the loss,
    evaluations)`` over one ``fit()`` of SEDS, with whichever driver SEDS uses now."""
    spent = {"driver": 0.0, "loss": 0.0, "n": 0}
    loss, driver = seds_module._objective, seds_module.minimize_lbfgsb

    def timed_loss(*args):
        c0 = time.process_time()
        try:
            return loss(*args)
        finally:
            spent["loss"] += time.process_time() - c0
            spent["n"] += 1

    def timed_driver(*args, **kwargs):
        c0 = time.process_time()
        try:
            return driver(*args, **kwargs)
        finally:
            spent["driver"] += time.process_time() - c0

    with _swapped(seds_module, "_objective", timed_loss), \
            _swapped(seds_module, "minimize_lbfgsb", timed_driver):
        fit()
    return 1e6 * (spent["driver"] - spent["loss"]) / spent["n"], spent["n"]


_FIRST_CALL = """
import time, numpy as np
from emds_lab.learning._seds_kernel import objective_2d
c0 = time.perf_counter()
objective_2d(np.zeros(11), np.ones((3, 2)), np.ones((3, 2)), 1, 0.1, 1.0, 1.0)
print(time.perf_counter() - c0)
"""


def _max_rel_diff(a, b, P) -> float:
    """The largest difference of two models' predictions at P, over b's largest."""
    pa, pb = a.predict(P), b.predict(P)
    return float(np.max(np.abs(pa - pb)) / np.max(np.abs(pb)))


def _kernel_figures(shapes, rounds: int) -> dict:
    """The compiled 2-D loss against round 16's numpy loss: per call, per SEDS fit, and
    the first call in a fresh process (numba's start-up and the on-disk cache's load)."""
    import subprocess
    import sys

    from emds_lab.learning._seds_kernel import objective_2d

    rng = np.random.default_rng(0)
    per_call = {}
    for n, K in ((150, 3), (800, 4)):
        theta = rng.normal(size=seds_module._Layout(K, 2).size)
        Z, Y = rng.normal(size=(n, 2)), rng.normal(size=(n, 2))
        args = (theta, Z, Y, K, 0.1, 1.0 / n, 3.0)
        times = {}
        for label, fn in (("now", objective_2d), ("numpy", _numpy_objective_2d)):
            fn(*args)
            runs = []
            for _ in range(5):
                c0 = time.process_time()
                for _ in range(200):
                    fn(*args)
                runs.append((time.process_time() - c0) / 200)
            times[label] = 1e6 * min(runs)
        per_call[f"n{n}_K{K}"] = {"now_us": times["now"], "numpy_us": times["numpy"],
                                  "speedup": times["numpy"] / times["now"]}
    fits = {}
    for shape in shapes:
        (X, V, g), P = _demos(shape)
        t, m = _alternate(lambda: seds_module.SEDS().fit(X, V, g), numpy_loss, rounds)
        a, b = m["now"], m["previous"]
        fits[shape] = {"now_s": t["now"], "numpy_s": t["previous"],
                       "speedup": t["previous"] / t["now"],
                       "n_components": {"now": a.n_components_, "numpy": b.n_components_},
                       "cv_errors": {"now": a.cv_errors_, "numpy": b.cv_errors_},
                       "loss": {"now": a.loss_, "numpy": b.loss_},
                       "prediction_max_rel_diff": _max_rel_diff(a, b, P)}
    gp_fits = {}
    for shape in shapes:
        (X, V, g), P = _demos(shape)
        od = seds_module.SEDS().fit(X, V, g)
        t, m = _alternate(lambda: gm.GPMDS(od).fit(X, V, g), numpy_gp_mean, rounds)
        a, b = m["now"], m["previous"]
        gp_fits[shape] = {"now_s": t["now"], "numpy_s": t["previous"],
                          "speedup": t["previous"] / t["now"],
                          "same_support": bool(np.array_equal(a.support_, b.support_)),
                          "kept": {"now": _kept(a), "numpy": _kept(b)},
                          "prediction_max_rel_diff": _max_rel_diff(a, b, P)}
    first = [float(subprocess.run([sys.executable, "-c", _FIRST_CALL], capture_output=True,
                                  text=True, check=True).stdout) for _ in range(3)]
    return {"per_call": per_call, "seds_fit": fits, "gpmds_fit": gp_fits,
            "first_call_s": first}


def _optimiser_figures(shapes, rounds: int) -> dict:
    out = {}
    for shape in shapes:
        (X, V, g), _ = _demos(shape)

        def fit():
            return seds_module.SEDS().fit(X, V, g)

        t, m = _alternate(fit, scipy_minimize, rounds)
        _, over = _alternate(lambda: _driver_overhead(fit), scipy_minimize, 1)
        out[shape] = {"now_s": t["now"], "scipy_s": t["previous"],
                      "speedup": t["previous"] / t["now"],
                      "same_model": _same_seds(m["now"], m["previous"]),
                      "overhead_us_per_evaluation": {"now": over["now"][0],
                                                     "scipy": over["previous"][0]},
                      "evaluations": over["now"][1]}
    return out


def _fit_figures(shapes, rounds: int) -> dict:
    seds_out, gp_out, guard_out = {}, {}, {}
    for shape in shapes:
        (X, V, g), P = _demos(shape)
        t, m = _alternate(lambda: seds_module.SEDS().fit(X, V, g), sklearn_mixture, rounds)
        seds_out[shape] = {"now_s": t["now"], "sklearn_s": t["previous"],
                           "speedup": t["previous"] / t["now"],
                           "same_model": _same_seds(m["now"], m["previous"]),
                           "n_components": m["now"].n_components_}
        od = m["now"]
        t, m = _alternate(lambda: gm.GPMDS(od).fit(X, V, g), previous_guard_order, rounds)
        kept = m["now"]
        tg, miss = _alternate(lambda: kept._rollout_miss(X, V, g), previous_frozen_radius,
                              rounds)
        guard_out[shape] = {"now_s": tg["now"], "previous_s": tg["previous"],
                            "speedup": tg["previous"] / tg["now"],
                            "miss_now": miss["now"], "miss_previous": miss["previous"]}
        gp_out[shape] = {"now_s": t["now"], "previous_s": t["previous"],
                         "speedup": t["previous"] / t["now"],
                         "same_model": _same(m["now"], m["previous"], P),
                         "kept_now": _kept(m["now"]), "kept_previous": _kept(m["previous"])}
    return {"seds_fit": seds_out, "guard": guard_out, "gpmds_fit": gp_out}


#: (shape, development seed, OD) whose full-strength map passed round 14's guard with a zero
#: of 1 + p + i q (found over seeds 200-209 of corners and the S-curve, SEDS and linear ODs)
ZERO_DRAWS = (("corners", 204, "linear"), ("corners", 208, "seds"), ("s_curve", 202, "seds"),
              ("s_curve", 202, "linear"), ("s_curve", 204, "linear"), ("s_curve", 206, "linear"))


def _zero_draw_figures() -> dict:
    from emds_lab.learning.demonstrations import stack_demonstrations
    from emds_lab.learning.metrics import dtw_distance, reproduce
    from emds_lab.learning.stable_linear import StableLinearDS
    from emds_lab.learning.synthetic import handwriting_demonstrations

    def rmse(f, X, V):
        return float(np.sqrt(np.mean(np.sum((f(X) - V) ** 2, axis=1))))

    out = {}
    for shape, seed, od_name in ZERO_DRAWS:
        demos = handwriting_demonstrations(shape, np.random.default_rng(seed), unit=1e-3)
        (X, V, g), (Xt, Vt, _) = (stack_demonstrations(demos[:4]),
                                  stack_demonstrations(demos[4:]))
        od = (seds_module.SEDS if od_name == "seds" else StableLinearDS)().fit(X, V, g)
        od_err = rmse(od.predict, Xt, Vt)

        def dtw(f):
            return float(np.mean([dtw_distance(r, d.pos)
                                  for r, d in zip(reproduce(f, demos[4:]), demos[4:])]))

        od_dtw = dtw(od.predict)
        row = {}
        for label, kw in (("full_strength", {"cut_width": 0.0}), ("cut_first", {})):
            m = gm.GPMDS(od, **kw).fit(X, V, g)
            row[label] = {"kept": _kept(m), "velocity_cut": 1.0 - rmse(m.predict, Xt, Vt) / od_err,
                          "dtw_ratio": dtw(m.predict) / od_dtw,
                          "zeros_left": len(m._zero_starts(X)) // 8}
        out[f"{shape}_{seed}_{od_name}"] = row
    return out


def run(quick: bool = False, blas_threads: int | None = 1) -> dict:
    """Figures (JSON-able dict); ``quick``: one shape, fewer cases, one round of fits."""
    shapes = ["s_curve"] if quick else ["loop", "corners", "s_curve"]
    with threadpool_limits(limits=blas_threads):
        out: dict = {"quick": quick,
                     "kernel": _kernel_figures(shapes, 1 if quick else 5),
                     "optimiser": _optimiser_figures(shapes, 1 if quick else 5),
                     "mixture": _mixture_figures(shapes, quick)}
        out.update(_fit_figures(shapes, 1 if quick else 3))
        if not quick:
            out["zeros_kept_before"] = _zero_draw_figures()
    return out
