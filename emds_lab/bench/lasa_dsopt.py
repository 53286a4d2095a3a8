"""``emds-lab-bench lasa --protocol ds-opt``: SEDS on LASA beside the published SEDS figures.

The protocol of the lab's ds-opt repository, under which its SEDS results
(``seds_stats_all.mat``) were published: the 26 shapes of the dataset without
``Multi_Models_1``-``4``, every 2nd sample with the dataset's own velocities, demonstrations
1-4 for training and 5-7 for testing. Figures, in mm and mm/s whatever unit the fit ran in:

- ``rmse``: velocity RMSE per point (the root of the mean over dimensions of the squared
  error), averaged over the points;
- ``edot``: mean ``|1 - cos|`` of predicted against demonstrated velocity;
- ``dtwd``: mean over demonstrations of the unnormalised DTW distance (sum of the Euclidean
  point costs along the warping path) between a rollout from the demonstration's start and
  the demonstration from its 20th sample on; rollouts by explicit Euler at ``DT`` = 0.01 s
  until the speed stays under 0.1 mm/s for 4 steps, at most 3,000 steps.

Each is given on the training (``train``) and the test (``test``) demonstrations, per shape
and as means over the shapes, fitted in mm and in m, beside the published figures
(``emds_lab/data/lasa_seds_dsopt_reference.csv``) and as ratios ours / published. ``fit_s``
is the fit's process CPU time (one BLAS thread); ``n_components`` the K SEDS chose. SEDS's
defaults were chosen on the synthetic handwriting shapes and the development shapes
``DEV`` (a third of the 26); ``summary`` gives the means over all shapes and over the
held-out ones (``held_out``) apart.
"""

from __future__ import annotations

import csv
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from emds_lab.learning.demonstrations import stack_demonstrations
from emds_lab.learning.metrics import dtw_sum
from emds_lab.learning.seds import SEDS

#: The published figures per shape (the ds-opt repository's SEDS results).
REFERENCE = Path(__file__).resolve().parents[1] / "data" / "lasa_seds_dsopt_reference.csv"
EXCLUDED = ("Multi_Models_1", "Multi_Models_2", "Multi_Models_3", "Multi_Models_4")
EVERY = 2  # every 2nd of the 1,000 samples
N_TRAIN = 4  # demonstrations 1-4 train, 5-7 test
DT = 0.01  # s, the rollouts' Euler step
MAX_STEPS = 3000
STOP_SPEED_MM = 0.1  # mm/s: a rollout ends once its speed stays below this ...
STOP_STEPS = 4  # ... for this many steps
DTW_FROM = 19  # the demonstration's samples from the 20th on enter the DTW distance
FIGURES = ("rmse", "edot", "dtwd")
#: The development shapes (every 3rd of the 26 in alphabetical order) on which, with the
#: synthetic handwriting shapes, SEDS's defaults were chosen; the others are held out.
DEV = ("Angle", "DoubleBendedLine", "JShape_2", "Leaf_1", "NShape", "Saeghe", "Snake",
       "Trapezoid", "Zshape")
UNITS = {"mm": 1.0, "m": 1e-3}
_QUICK = ("Sshape",)


def reference() -> dict[str, dict[str, float]]:
    """The published per-shape figures: ``{shape: {column: value}}`` (mm, mm/s)."""
    with open(REFERENCE, newline="") as fh:
        rows = csv.DictReader(line for line in fh if not line.startswith("#"))
        return {r["shape"]: {k: float(v) for k, v in r.items() if k != "shape"} for r in rows}


def point_rmse(P: np.ndarray, V: np.ndarray) -> float:
    """Mean over points of the root of the mean over dimensions of ``(P - V)**2``."""
    return float(np.mean(np.sqrt(np.mean((P - V) ** 2, axis=1))))


def direction_error(P: np.ndarray, V: np.ndarray) -> float:
    """Mean ``|1 - cos|`` of the angle between ``P`` and ``V`` (rows, shape (n, d))."""
    norm = np.linalg.norm(P, axis=1) * np.linalg.norm(V, axis=1)
    cos = np.sum(P * V, axis=1) / np.maximum(norm, 1e-300)
    return float(np.mean(np.abs(1.0 - cos)))


def rollout(field, x0: np.ndarray, stop_speed: float) -> np.ndarray:
    """Explicit Euler from ``x0`` at ``DT`` until the speed has stayed under ``stop_speed``
    for ``STOP_STEPS`` steps or ``MAX_STEPS`` steps; shape (T, d), the start included."""
    x = np.asarray(x0, dtype=float)[None, :]
    out, slow = [x[0]], 0
    for _ in range(MAX_STEPS):
        v = field(x)
        x = x + DT * v
        out.append(x[0])
        slow = slow + 1 if np.linalg.norm(v) < stop_speed else 0
        if slow >= STOP_STEPS:
            break
    return np.array(out)


def evaluate(model, demos, unit: float) -> dict[str, float]:
    """``rmse``, ``edot``, ``dtwd`` of ``model`` on ``demos`` (fitted in ``unit`` x mm),
    in mm and mm/s."""
    X, V, _ = stack_demonstrations(demos)
    P = model.predict(X)
    dtwd = [dtw_sum(rollout(model.predict, d.pos[0], STOP_SPEED_MM * unit), d.pos[DTW_FROM:])
            for d in demos]
    return {"rmse": point_rmse(P, V) / unit, "edot": direction_error(P, V),
            "dtwd": float(np.mean(dtwd)) / unit}


def _shape(name: str) -> dict[str, Any]:
    from emds_lab.learning.lasa import lasa_demonstrations

    out: dict[str, Any] = {}
    with threadpool_limits(limits=1, user_api="blas"):
        for unit_name, unit in UNITS.items():
            demos = lasa_demonstrations(name, every=EVERY, unit=unit, file_velocities=True)
            train, test = demos[:N_TRAIN], demos[N_TRAIN:]
            X, V, g = stack_demonstrations(train)
            c0 = time.process_time()
            model = SEDS().fit(X, V, g)
            fit_s = time.process_time() - c0
            tr, te = evaluate(model, train, unit), evaluate(model, test, unit)
            out[unit_name] = {**{f"{k}_train": tr[k] for k in FIGURES},
                              **{f"{k}_test": te[k] for k in FIGURES},
                              "n_components": int(model.n_components_), "fit_s": fit_s}
    return out


def _keys() -> list[str]:
    return [f"{k}_{s}" for s in ("train", "test") for k in FIGURES]


def summarise(shapes: dict[str, dict], ref: dict[str, dict], held_out: bool = True
              ) -> dict[str, Any]:
    """Means over the shapes, ours (per unit) and published, and their ratios; with
    ``held_out``, the same over the shapes not in ``DEV`` under ``held_out``."""
    names = [n for n in shapes if n in ref]
    pub = {k: float(np.mean([ref[n][f"{k}_mean"] for n in names])) for k in _keys()}
    out: dict[str, Any] = {"n_shapes": len(names), "published": pub}
    for unit in UNITS:
        ours = {k: float(np.mean([shapes[n][unit][k] for n in names])) for k in _keys()}
        out[unit] = {**ours, **{f"{k}_ratio": ours[k] / pub[k] for k in _keys()},
                     "fit_s_max": max(shapes[n][unit]["fit_s"] for n in names),
                     "fit_s_mean": float(np.mean([shapes[n][unit]["fit_s"] for n in names])),
                     "worst_rmse_test_ratio": max(
                         ((shapes[n][unit]["rmse_test"] / ref[n]["rmse_test_mean"], n)
                          for n in names))}
    out["mm_vs_m_max_rel_diff"] = max(
        abs(shapes[n]["mm"][k] - shapes[n]["m"][k]) / max(abs(shapes[n]["mm"][k]), 1e-300)
        for n in names for k in _keys())
    rest = {n: v for n, v in shapes.items() if n not in DEV}
    if held_out and rest and len(rest) < len(shapes):
        out["held_out"] = summarise(rest, ref, held_out=False)
    return out


def names() -> list[str]:
    """The protocol's 26 shapes."""
    from emds_lab.learning.lasa import lasa_names

    return [n for n in lasa_names() if n not in EXCLUDED]


def run(quick: bool = False, jobs: int = 2) -> dict[str, Any]:
    """Figures per shape (ours and published side by side) and the means; ``quick``: the S
    shape only (a smoke test)."""
    try:
        shape_names = list(_QUICK) if quick else names()
    except ModuleNotFoundError as err:
        return {"error": f"not available: {err}"}
    from joblib import Parallel, delayed

    ref = reference()
    results = Parallel(n_jobs=1 if quick else jobs, backend="loky")(
        delayed(_shape)(n) for n in shape_names)
    shapes = {n: {**r, "published": {k: ref[n][f"{k}_mean"] for k in _keys()}
                  | {"K_median": ref[n]["K_median"]}}
              for n, r in zip(shape_names, results)}
    return {"protocol": "ds-opt", "quick": quick, "every": EVERY, "train": [1, 2, 3, 4],
            "test": [5, 6, 7], "machine": platform.machine(),
            "seds_defaults_chosen_on": ["synthetic handwriting shapes", *DEV], "shapes": shapes,
            "summary": summarise(shapes, ref)}
