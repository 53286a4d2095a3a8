"""Save and load any learned model as an artifact (see :mod:`.artifacts` for the format).

Kinds:

``stable_linear_ds``
    :class:`.StableLinearDS` (arrays ``A``, ``attractor``)
``seds``
    :class:`.SEDS` (``priors``, ``means``, ``chol``, ``A``, ``attractor``)
``linear_ds``
    :class:`emds_lab.ds.LinearDS` (``A``, ``attractor``; param ``max_speed``)
``gp_mds``
    :class:`.GPMDS` (``gp.X``, ``gp.Y``, ``gp.L``, ``gp.w``, ``gp.alpha`` and its original
    dynamics nested under ``od``)
``gp_activation``
    :class:`emds_lab.ds.GPActivation` (training samples ``S``, ``H`` and the exact fitted
    kernel values; rebuilt by a deterministic refit with those values fixed)

Every kind reloads bit-identically: predictions of the loaded model equal the saved
model's exactly.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from emds_lab.ds import GPActivation, LinearDS

from .artifacts import (
    ArtifactError,
    check_param,
    check_shape,
    load_artifact,
    nest_state,
    save_artifact,
    unnest_state,
)
from .gpmds import GPMDS
from .seds import SEDS
from .stable_linear import StableLinearDS

__all__ = ["model_state", "model_from_state", "save_model", "load_model"]

State = tuple[str, dict[str, Any], dict[str, np.ndarray]]


def model_state(model: Any) -> State:
    """``(kind, params, arrays)`` of a fitted model of a known kind."""
    if isinstance(model, GPMDS):
        kind, params, arrays = model.get_state()
        nest_state("od", model_state(model.od), params, arrays)
        return kind, params, arrays
    if isinstance(model, (StableLinearDS, SEDS)):
        return model.get_state()
    if isinstance(model, LinearDS):
        params = {"max_speed": None if model.max_speed is None else float(model.max_speed)}
        return "linear_ds", params, {"A": model.A, "attractor": model.attractor}
    if isinstance(model, GPActivation):
        params, arrays = model.get_params_state()
        k = model.gp_.kernel_
        params = dict(params)
        params["input_dim"] = int(model.input_dim)
        params["kernel_exact"] = {
            "constant_value": float(k.k1.k1.constant_value),
            "length_scale": np.atleast_1d(k.k1.k2.length_scale).astype(float).tolist(),
            "noise_level": float(k.k2.noise_level),
        }
        return "gp_activation", params, dict(arrays)
    raise ArtifactError(f"cannot store a model of type {type(model).__name__}")


def model_from_state(kind: str, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> Any:
    """Rebuild a model from :func:`model_state` output."""
    if kind == StableLinearDS.kind:
        return StableLinearDS.from_state(params, arrays)
    if kind == SEDS.kind:
        return SEDS.from_state(params, arrays)
    if kind == "linear_ds":
        A = check_shape(arrays, "A", (None, None), kind)
        A = check_shape(arrays, "A", (A.shape[0], A.shape[0]), kind)
        check_shape(arrays, "attractor", (A.shape[0],), kind)
        max_speed = check_param(params, "max_speed", kind, allow_none=True)
        try:
            return LinearDS(arrays["A"], arrays["attractor"], max_speed=max_speed)
        except ValueError as exc:
            raise ArtifactError(f"{kind}: {exc}", None, "A") from exc
    if kind == GPMDS.kind:
        od = model_from_state(*unnest_state("od", params, arrays))
        return GPMDS.from_state(od, params, arrays)
    if kind == "gp_activation":
        return _gp_activation_from_state(params, arrays)
    raise ArtifactError(
        f"unknown model kind {kind!r} (known: stable_linear_ds, seds, linear_ds, gp_mds, "
        "gp_activation)"
    )


def _gp_activation_from_state(params: dict[str, Any], arrays: dict[str, np.ndarray]):
    where = "gp_activation"
    S = check_shape(arrays, "S", (None, None), where)
    H = check_shape(arrays, "H", (S.shape[0],), where)
    if S.shape[0] == 0 or np.any(H < 0) or np.any(H > 1):
        raise ArtifactError(f"{where}: array 'H' must hold values in [0, 1] (n > 0)", None, "H")
    for name in ("signal_std", "signal_variance", "noise_variance"):
        check_param(params, name, where, 1.0, positive=name != "noise_variance")
    for ls in np.atleast_1d(params.get("length_scale", 1.0)).tolist():
        check_param({"length_scale": ls}, "length_scale", where)
    model = GPActivation.from_params_state(params, arrays)
    exact = params.get("kernel_exact")
    if exact is not None:
        # Refit with the exact stored kernel values (sqrt/square round trips of the
        # std parameters can change the last bit).
        ls = exact["length_scale"]
        kernel = ConstantKernel(exact["constant_value"], "fixed") * RBF(
            ls[0] if len(ls) == 1 else np.asarray(ls), "fixed"
        ) + WhiteKernel(exact["noise_level"], "fixed")
        model.gp_ = GaussianProcessRegressor(kernel=kernel, optimizer=None, normalize_y=False)
        model.gp_.fit(model.S_train_, model.H_train_ - model.prior_mean)
    return model


def save_model(path: str | Path, model: Any) -> Path:
    """Save a fitted model; returns the JSON path (``<prefix>.json`` + ``<prefix>.npz``)."""
    kind, params, arrays = model_state(model)
    return save_artifact(path, kind, params, arrays)


def load_model(path: str | Path, kind: str | None = None) -> Any:
    """Load a model saved by :func:`save_model` (optionally checking its kind).

    Every malformed artifact raises :class:`ArtifactError` naming the file (a missing or
    mistyped parameter too, not a ``KeyError`` or ``TypeError``).
    """
    found, params, arrays = load_artifact(path, kind)
    try:
        return model_from_state(found, params, arrays)
    except ArtifactError as exc:
        if exc.file is None:
            raise ArtifactError(f"{path}: {exc}", path, exc.field) from exc
        raise
    except (KeyError, TypeError, IndexError, ValueError) as exc:
        raise ArtifactError(f"{path}: malformed {found!r} artifact ({type(exc).__name__}: "
                            f"{exc})", path) from exc
