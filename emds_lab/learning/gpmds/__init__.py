"""GP-MDS: the LMDS reshaping learned from demonstrations (Kronander et al., 2015).

A :class:`GPMDS` is a reshaping map (``dim``, ``rotation(X)``, ``speed(X)``) learned on
top of a given, fitted original dynamics (OD) f. It plugs into
:class:`emds_lab.ds.Modulation` where a programmed map does; the Modulation clamps kappa
to ``[kappa_min, kappa_max]`` (kappa_min > -1), so ``det M > 0``.

Model: independent zero-mean GPs with a squared-exponential kernel, one support set and
one Cholesky factor for all outputs. In 3-D (``target_form="velocity"``, the default) they
regress the demonstrated velocity (in units of the RMS speed s) and the constant 1, giving
``g(x)`` and ``r(x)``; the reshaped velocity is ``s g(x) + (1 - r(x)) f(x)``, the GP's
velocity near the data and the OD's away from it, and M(x) is the rotation and speed
factor that take f(x) there. The residuals are thus taken against f at the query point,
not at the training points: where the demonstrations start apart and the OD's field varies
across their bundle, a map fitted to ``(f(x_i), v_i)`` and applied to ``f(x)`` at a
neighbouring x carries that variation into the prediction (on the development draws of
``emds-lab-bench learning``'s 3-D set, a k-NN average of the velocities cuts SEDS's
held-out error several times more than the same average of the residuals). With
``"angle"`` (or ``"complex"``) the 3-D outputs are the reshaping targets of
:mod:`emds_lab.learning.targets`, the rotation vector and kappa. In 2-D
(``target_form="complex"``, the default) they are ``(p, q)`` with
``1 + p + i q = (1 + kappa) e^{i phi}``, i.e. ``M = I + [[p, -q], [q, p]]``: no angle is
unwrapped, so a noisy slow point cannot put a stretch of demonstration a full turn away
from its neighbours (the ``"angle"`` form regresses the unwrapped angle instead).

Fit:

1. hyper-parameters by marginal likelihood, then, with ``validate=True``, a grid scored
   on held-out demonstrations (a learned OD refitted on each fold, so that it too is
   scored on demonstrations it has not seen); only candidates better than the OD held out
   are kept (:mod:`.hyperparameters`), and of those only the ones whose held-out rollouts
   are no worse than the OD's, in DTW and arrival time (:mod:`.acceptance`);
2. the support set, dense or greedily sparse (:mod:`.support`);
3. the guards: lower training error than the OD's, rollouts from the training starts with
   a DTW within 1.05 times the OD's, and every rollout of
   :mod:`.guard` reaching the attractor within 3 demonstration durations, integrated as the
   model is run (explicit Euler at the demonstrations' step or the plant's control period,
   ``guard_method``, ``guard_dt``); a map that fails is rescued in a fixed order
   (cut near the zeros of ``1 + p + i q``, larger identity ball, shrink toward the OD;
   :mod:`.rescue`, :mod:`.zeros`); if none passes, the model is the OD itself. So GP-MDS
   is never worse than its OD on the data it could check.

Within ``identity_radius_`` of the attractor M = I (blending to the full map at twice
that), so the Jacobian at the attractor is the OD's and the attractor stays locally
asymptotically stable. Far from the support points the GPs return to 0 and M -> I
(:meth:`GPMDS.influence_bound`). The length scale is chosen in units of L, the RMS
distance of the demonstrations to the attractor: the same motion in mm or m gives the
same field up to the scale. :meth:`GPMDS.partial_fit` adds demonstrations greedily
without refitting (each accepted point extends the Cholesky factor by one row).

The choices are justified by tests: ``tests/learning/test_gpmds_heldout.py`` (complex
form, guard), ``test_gpmds_shrink.py`` (zeros, cut, shrink), ``test_gpmds_support.py``
(dense against sparse), ``test_lasa.py`` (identity ball on real handwriting), and by
``emds-lab-bench learning`` and ``emds-lab-bench lasa``; ``docs/learning.md`` gives the
rationale at length.
"""

from ._params import check_od
from .estimator import GPMDS
from .rescue import RESCUES

__all__ = ["GPMDS", "RESCUES", "check_od"]
