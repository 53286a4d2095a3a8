"""L-BFGS-B, driven without ``scipy.optimize.minimize``'s per-call wrappers.

A SEDS fit runs about twenty L-BFGS-B optimisations and a few thousand evaluations of a
cheap loss. Outside the loss ``minimize`` spends a sizeable fraction of that again per
evaluation in its wrappers (``ScalarFunction``'s copies and ``array_equal`` checks,
``MemoizeJac``, the array-API helpers, a result object per iteration); this driver skips
them.

:func:`minimize_lbfgsb` runs the loop of scipy's own ``_minimize_lbfgsb`` round the same
compiled routine (``scipy.optimize._lbfgsb.setulb``, one L-BFGS-B step per call): the same
bounds encoding, ``factr = ftol / eps``, ``pgtol = gtol``, 10 corrections, 20 line-search
steps, and the same stopping rules. So it visits the same points and returns the same
bits as ``minimize(..., method="L-BFGS-B", jac=True)``; a test holds it to that.

``setulb`` is not public. Its interface is the one of scipy >= 1.15 (the C translation of
the Fortran code) and is recognised by its docstring. With any other interface
:data:`FAST` is False and :func:`minimize_lbfgsb` calls ``scipy.optimize.minimize``.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.optimize import OptimizeResult, minimize

try:  # the compiled routine and its calling convention (see the module docstring)
    from scipy.optimize import _lbfgsb
    from scipy.optimize._lbfgsb_py import status_messages, task_messages

    _SIGNATURE = "setulb(m,x,l,u,nbd,f,g,factr,pgtol,wa,iwa,task,lsave,isave,dsave,maxls,ln_task)"
    FAST = "".join((_lbfgsb.setulb.__doc__ or "").split("\n")[0].split()) == _SIGNATURE
except (ImportError, AttributeError):  # pragma: no cover - another scipy
    FAST = False

__all__ = ["FAST", "minimize_lbfgsb"]

_MAXCOR, _MAXLS, _MAXFUN, _GTOL = 10, 20, 15000, 1e-5  # scipy's defaults


def minimize_lbfgsb(fun: Callable, x0: np.ndarray, args: tuple, bounds: list[tuple],
                    maxiter: int, ftol: float) -> OptimizeResult:
    """``scipy.optimize.minimize(fun, x0, args, jac=True, method="L-BFGS-B", bounds=bounds,
    options={"maxiter": maxiter, "ftol": ftol})``, the same result to the last bit.

    ``fun(x, *args)`` returns ``(f, gradient)``; ``bounds`` holds ``(low, high)`` per
    entry, None for no bound. The result has ``x``, ``fun``, ``jac``, ``nit``, ``nfev``,
    ``status`` (0 converged, 1 iteration or evaluation cap, 2 other), ``success`` and
    ``message``."""
    if not FAST:
        return minimize(fun, x0, args=args, jac=True, method="L-BFGS-B", bounds=bounds,
                        options={"maxiter": maxiter, "ftol": ftol})
    n = len(x0)
    lo = np.array([-np.inf if b[0] is None else float(b[0]) for b in bounds])
    hi = np.array([np.inf if b[1] is None else float(b[1]) for b in bounds])
    if np.any(lo > hi):
        raise ValueError("L-BFGS-B: a lower bound is greater than its upper bound")
    x = np.clip(np.asarray(x0, dtype=np.float64).ravel(), lo, hi)
    has_lo, has_hi = np.isfinite(lo), np.isfinite(hi)
    # scipy's encoding: 0 unbounded, 1 lower only, 2 both, 3 upper only
    nbd = np.where(has_lo, np.where(has_hi, 2, 1), np.where(has_hi, 3, 0)).astype(np.int32)
    low, high = np.where(has_lo, lo, 0.0), np.where(has_hi, hi, 0.0)
    factr = ftol / np.finfo(float).eps
    m = _MAXCOR
    f, g = np.array(0.0), np.zeros(n)
    wa = np.zeros(2 * m * n + 5 * n + 11 * m * m + 8 * m)
    iwa = np.zeros(3 * n, dtype=np.int32)
    task, ln_task = np.zeros(2, dtype=np.int32), np.zeros(2, dtype=np.int32)
    lsave, isave, dsave = (np.zeros(4, dtype=np.int32), np.zeros(44, dtype=np.int32),
                           np.zeros(29))
    nit = nfev = 0
    seen = None  # the last point evaluated (minimize does not evaluate one point twice)
    while True:
        g = g.astype(np.float64)  # a copy, as in scipy: setulb may write to it
        _lbfgsb.setulb(m, x, low, high, nbd, f, g, factr, _GTOL, wa, iwa, task, lsave,
                       isave, dsave, _MAXLS, ln_task)
        if task[0] == 3:  # f and g wanted at x
            if seen is None or (x != seen).any():
                seen = x.copy()  # setulb moves x in place; the loss gets this copy
                f, g = fun(seen, *args)
                nfev += 1
        elif task[0] == 1:  # a new iterate
            nit += 1
            if nit >= maxiter:
                task[0], task[1] = 5, 504
            elif nfev > _MAXFUN:
                task[0], task[1] = 5, 502
        else:
            break
    status = 0 if task[0] == 4 else 1 if (nit >= maxiter or nfev > _MAXFUN) else 2
    message = (f"{status_messages.get(int(task[0]), 'STOP')}: "
               f"{task_messages.get(int(task[1]), int(task[1]))}")  # as minimize words them
    return OptimizeResult(x=x, fun=float(f), jac=g, nit=nit, nfev=nfev, status=status,
                          success=status == 0, message=message)
