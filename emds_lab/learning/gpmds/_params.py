"""Parameter checks shared by the parts of GP-MDS."""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.exceptions import NotFittedError

from .._od_base import LearnedOD

AUTO = "auto"
#: identity radius (units of L) of ``identity_radius="auto"`` before any rescue grows it
IDENTITY_FRACTION = 0.05
#: a kept map's rollouts have a mean DTW to the demonstrations at most this times the OD's
DTW_SLACK = 1.05


def is_auto(v: Any) -> bool:
    """The value is ``"auto"`` (chosen from the data)."""
    return isinstance(v, str) and v == AUTO


def positive(name: str, v: Any, allow_zero: bool = False) -> float:
    """``v`` as a float if it is a positive (or, with ``allow_zero``, >= 0) number."""
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not np.isfinite(v) \
            or not (v >= 0 if allow_zero else v > 0):
        raise ValueError(f"{name} must be {'>= 0' if allow_zero else 'positive'} or 'auto', "
                         f"got {v!r}")
    return float(v)


def check_od(od: Any, where: str = "GPMDS") -> Any:
    """A fitted original dynamics (``dim``, ``attractor``, callable) or a clear error."""
    if od is None:
        raise ValueError(f"{where}: od is None; pass a fitted original dynamics "
                         "(e.g. SEDS().fit(X, y)) as od")
    if isinstance(od, LearnedOD) and not hasattr(od, "attractor_"):
        raise NotFittedError(f"{where}: the original dynamics {type(od).__name__} is not fitted; "
                             "fit it first (GP-MDS reshapes a given, fitted OD)")
    if not (callable(od) and hasattr(od, "dim") and hasattr(od, "attractor")):
        raise ValueError(f"{where}: od {type(od).__name__} is not an original dynamics (needs "
                         "dim, attractor and od(X) -> (n, d) velocities)")
    return od
