"""Builders that turn config nodes into model objects.

Each builder takes plain values (lists, floats) exactly as they stand in YAML and returns an
object of :mod:`emds_lab.ds` or :mod:`emds_lab.signals`. YAML names a builder (or a class)
with ``_target_``; its schema, in :mod:`emds_lab.tasks.schemas`, says which keys it takes.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from emds_lab.budgets import read_npz
from emds_lab.ds import (
    BumpLocality,
    GaussianLocality,
    GPActivation,
    IdentityMap,
    LinearDS,
    Modulation,
    ProgrammedMap,
)


def linear_od(A, attractor, max_speed=None) -> LinearDS:
    """``xdot = -A (x - x*)``; a scalar A means ``A * I``."""
    attractor = np.asarray(attractor, dtype=float)
    A = np.asarray(A, dtype=float)
    if A.ndim == 0:
        A = A * np.eye(attractor.size)
    return LinearDS(A, attractor, max_speed=max_speed)


def _locality(locality: dict, dim: int):
    kind = locality.get("kind", "bump")
    center = locality.get("center") or [0.0] * dim
    if len(center) != dim:
        raise ValueError(f"modulation.locality.center must have {dim} values, got {center}")
    if kind == "bump":
        return BumpLocality(center, locality["radius"], locality.get("inner_radius", 0.0))
    if kind == "gaussian":
        return GaussianLocality(center, locality["radius"])
    if kind == "none":
        return lambda X: np.ones(np.shape(X)[0])
    raise ValueError(f"modulation.locality.kind must be 'bump', 'gaussian' or 'none', got {kind!r}")


def programmed_modulation(
    dim: int,
    phi_c_deg: float = 0.0,
    speed_factor: float = 1.0,
    axis=None,
    locality: dict | None = None,
    kappa_min: float = -0.9,
    kappa_max: float = 10.0,
    identity_radius: float = 0.0,
    relative_to_attractor: bool = False,
) -> Modulation:
    """The paper's section III-D maps: ``phi = l(x) phi_c``, ``kappa = l(x) (k - 1)``."""
    reshaping = ProgrammedMap(
        dim,
        np.deg2rad(phi_c_deg),
        _locality(locality or {"kind": "bump", "radius": 1.0}, dim),
        speed_factor=speed_factor,
        axis=axis,
    )
    return Modulation(reshaping, kappa_min, kappa_max, identity_radius, relative_to_attractor)


def identity_modulation(dim: int) -> Modulation:
    """M = I: the original dynamics unchanged."""
    return Modulation(IdentityMap(dim))


def load_samples(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read teacher samples: an ``.npz`` with arrays ``s`` (n,) or (n, m) and ``h`` (n,)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"hs_model.samples: no file {path}")
    try:
        data = read_npz(path, members=("s", "h"))
        missing = {"s", "h"} - set(data)
        if missing:
            raise ValueError(f"{path}: missing arrays {sorted(missing)}; expected 's' and 'h'")
        s, h = np.asarray(data["s"], dtype=float), np.asarray(data["h"], dtype=float)
    except (OSError, ValueError) as err:
        raise ValueError(f"{path}: not a readable samples file ({err})") from err
    s = s[:, None] if s.ndim == 1 else s
    if s.ndim != 2 or h.ndim != 1 or s.shape[0] != h.shape[0]:
        raise ValueError(f"{path}: expected s (n, m) and h (n,), got {s.shape} and {h.shape}")
    return s, h


def gp_activation(
    samples: str | None = None,
    s: list | None = None,
    h: list | None = None,
    length_scale=0.1,
    signal_std: float = 1.0,
    noise_std: float = 0.05,
    prior_mean: float = 0.0,
    optimize: bool = False,
    max_samples: int | None = None,
) -> GPActivation:
    """GP h_s fitted from a samples file (``samples``) or inline ``s`` / ``h`` lists.

    ``max_samples`` thins a long file to that many evenly spaced samples (the GP's cost
    grows with n^3 to fit and n per prediction).
    """
    if samples is not None:
        S, H = load_samples(samples)
    elif s is not None and h is not None:
        S, H = np.asarray(s, dtype=float), np.asarray(h, dtype=float)
    else:
        raise ValueError(
            "hs_model (gp) needs either 'samples' (an .npz file) or inline 's' and 'h'"
        )
    if max_samples is not None and S.shape[0] > max_samples:
        keep = np.linspace(0, S.shape[0] - 1, int(max_samples)).round().astype(int)
        S, H = S[keep], H[keep]
    key = (hashlib.sha256(np.ascontiguousarray(S).tobytes() + b"|" +
                          np.ascontiguousarray(H).tobytes()).hexdigest(), S.shape,
           json.dumps(np.asarray(length_scale, dtype=float).tolist()),
           float(signal_std), float(noise_std), float(prior_mean), bool(optimize))
    model = _GP_FITS.get(key)
    if model is None:  # the fit is deterministic: every trial of a sweep worker shares it
        model = GPActivation(length_scale, signal_std, noise_std, prior_mean, optimize).fit(S, H)
        _GP_FITS[key] = model
        while len(_GP_FITS) > 8:
            _GP_FITS.pop(next(iter(_GP_FITS)))
    return model


#: Fitted GP activations of this process, by samples and hyper-parameters. Every
#: Experiment 1 trial uses the same teacher samples (an n^3 Cholesky to fit): a sweep
#: worker fits them once. GPActivation is not changed by predicting.
_GP_FITS: dict[tuple, GPActivation] = {}
