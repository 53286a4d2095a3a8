"""Artifact state of GP-MDS: hyper-parameters, fitted values and arrays, and back."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..artifacts import ArtifactError, check_param
from ..gp import IncrementalGP
from ._params import check_od, is_auto
from .rescue import RESCUE_NAMES

if TYPE_CHECKING:
    from .estimator import GPMDS


class ArtifactState:
    """``get_state`` / ``from_state`` of GPMDS (mixin): JSON params and numpy arrays."""

    def hyperparameters(self) -> dict[str, Any]:
        """Constructor arguments except ``od`` (JSON values; "auto" kept as given)."""
        def num(v):
            return v if is_auto(v) else float(v)
        return {
            "length_scale": num(self.length_scale), "signal_std": num(self.signal_std),
            "noise_std": num(self.noise_std), "speed_threshold": float(self.speed_threshold),
            "angle_threshold": float(self.angle_threshold), "min_speed": num(self.min_speed),
            "kappa_min": float(self.kappa_min), "kappa_max": float(self.kappa_max),
            "max_support": None if self.max_support is None else int(self.max_support),
            "relative_to_attractor": bool(self.relative_to_attractor),
            "identity_radius": num(self.identity_radius), "validate": bool(self.validate),
            "target_form": str(self.target_form), "support": str(self.support),
            "cut_width": float(self.cut_width), "guard_method": str(self.guard_method),
            "guard_dt": num(self.guard_dt),
        }

    def fitted_values(self) -> dict[str, Any]:
        """The hyper-parameter values used and the validation record (for artifacts, logs)."""
        self._check_fitted()
        return {"input_scale": float(self.input_scale_),
                "length_scale_fitted": float(self.length_scale_),
                "signal_std_fitted": float(self.signal_std_),
                "noise_std_fitted": float(self.noise_std_),
                "min_speed_fitted": float(self.min_speed_),
                "identity_radius_fitted": float(self.identity_radius_),
                "data_length_scale": float(self.data_length_scale_),
                "velocity_scale": float(self.velocity_scale_),
                "rescue": self.rescue_,
                "validation": self.validation_}

    def get_state(self) -> tuple[str, dict[str, Any], dict[str, np.ndarray]]:
        """``(kind, params, arrays)`` without the OD (the registry nests the OD)."""
        self._check_fitted()
        gp_params, gp_arrays = self.gp_.get_state()
        params = self.hyperparameters()
        params.update(self.fitted_values())
        params.update({"gp": gp_params, "n_seen": self.n_seen_, "n_skipped": self.n_skipped_,
                       "cut_floor": self.cut_floor_, "cut_sigma": self.cut_sigma_})
        arrays = {f"gp.{k}": v for k, v in gp_arrays.items()}
        arrays["cut_points"] = self.cut_points_
        return self.kind, params, arrays

    @classmethod
    def from_state(cls, od, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> "GPMDS":
        """Rebuild on ``od`` from :meth:`get_state` output (bit-identical predictions),
        validated: positive hyper-parameters, a consistent support set and factor."""
        where = cls.kind
        hp = {k: params[k] for k in cls().hyperparameters() if k in params}
        hp.setdefault("target_form", "angle")  # artifacts written before the complex form
        hp.setdefault("support", "sparse")  # artifacts written before the dense support
        model = cls(od, **hp)
        try:
            model._check_params()
        except ValueError as exc:
            raise ArtifactError(f"{where}: {exc}") from exc
        check_od(od, where)
        if not isinstance(params.get("gp"), dict):
            raise ArtifactError(f"{where}: param 'gp' missing or not an object", None, "gp")
        gp_arrays = {k[3:]: v for k, v in arrays.items() if k.startswith("gp.")}
        model.gp_ = IncrementalGP.from_state(params["gp"], gp_arrays, where=where)
        model.n_features_in_ = int(od.dim)
        if model.gp_.input_dim != model.n_features_in_:
            raise ArtifactError(f"{where}: gp input_dim {model.gp_.input_dim} differs from the "
                                f"OD's dimension {model.n_features_in_}", None, "gp.input_dim")
        model.input_scale_ = check_param(params, "input_scale", where, 1.0)
        model.length_scale_ = model.gp_.length_scale * model.input_scale_
        model.signal_std_ = model.gp_.signal_std
        model.noise_std_ = model.gp_.noise_std
        model.min_speed_ = float(check_param(params, "min_speed_fitted", where,
                                             1e-3 if is_auto(model.min_speed)
                                             else model.min_speed, positive=False))
        model.identity_radius_ = float(check_param(
            params, "identity_radius_fitted", where,
            0.0 if is_auto(model.identity_radius) else model.identity_radius, positive=False))
        model.data_length_scale_ = check_param(params, "data_length_scale", where, 1.0)
        model.velocity_scale_ = check_param(params, "velocity_scale", where, 1.0)
        model.validation_ = params.get("validation")
        model.rescue_ = params.get("rescue")
        if model.rescue_ is not None and model.rescue_ not in RESCUE_NAMES:
            raise ArtifactError(f"{where}: param 'rescue' = {model.rescue_!r}, expected null "
                                f"or one of {list(RESCUE_NAMES)}", None, "rescue")
        model.n_seen_ = int(params.get("n_seen", 0))
        model.n_skipped_ = int(params.get("n_skipped", 0))
        # the cut (artifacts written before it have none)
        d = model.n_features_in_
        points = np.asarray(arrays.get("cut_points", np.empty((0, d))), dtype=float)
        if points.ndim != 2 or points.shape[1] != d or not np.all(np.isfinite(points)):
            raise ArtifactError(f"{where}: array 'cut_points' has shape {points.shape}, expected "
                                f"(m, {d}) finite", None, "cut_points")
        floor = check_param(params, "cut_floor", where, 1.0)
        sigma = check_param(params, "cut_sigma", where, 1.0)
        if len(points) and not floor <= 1.0:
            raise ArtifactError(f"{where}: param 'cut_floor' = {floor}, expected in (0, 1]",
                                None, "cut_floor")
        model._set_cut(points, floor, sigma)
        return model
