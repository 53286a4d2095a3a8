"""Plain-python entry points for learning tasks (``learn_od``, ``learn_gpmds``, ``learn_hs``).

Each takes a config mapping (a dict, or an OmegaConf ``DictConfig``: anything with
``items()``) whose keys are the fields of the matching dataclass below; unknown keys and
missing required keys raise ``ValueError`` naming the key. The dataclasses can be
registered as Hydra structured configs. Each function fits, measures, optionally saves
the artifact and a plot into ``out_dir``, and returns a :class:`LearnResult`.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from emds_lab.ds import EMDS

from .activation_learning import (
    fit_activation_from_samples,
    fit_activation_from_velocities,
    load_activation_samples,
)
from .demonstrations import Demonstration, load_demonstrations, stack_demonstrations
from .gpmds import GPMDS
from .metrics import dtw_distance, relative_velocity_error, reproduce
from .registry import load_model, save_model
from .seds import SEDS
from .stable_linear import StableLinearDS

log = logging.getLogger(__name__)

__all__ = [
    "ODLearnConfig", "GPMDSLearnConfig", "HsLearnConfig", "LearnResult",
    "fit_od_from_config", "fit_gpmds_from_config", "fit_hs_from_config",
    "reproduction_report", "fit_od", "load_od", "load_gpmds_modulation", "load_activation",
]


@dataclass
class ODLearnConfig:
    """Keys of ``learn_od``.

    demos: demonstrations file or folder (see :mod:`.demonstrations`).
    method: ``"linear"`` (:class:`.StableLinearDS`) or ``"seds"`` (:class:`.SEDS`).
    attractor: x* or null (mean of the demonstrations' last points).
    n_components: SEDS components, null = by held-out demonstrations up to ``max_components``.
    margin: contraction margin (1/s) or "auto" (0.3 / the data time scale).
    holdout: indices of demonstrations kept out of the fit and used for the report.
    """

    demos: str = "???"
    method: str = "seds"
    attractor: list[float] | None = None
    margin: Any = "auto"
    n_components: int | None = None
    max_components: int = 6
    max_iter: int = 500
    seed: int = 0
    velocity_window: int = 7
    holdout: list[int] = field(default_factory=list)
    artifact: str = "od"
    plot: bool = True


@dataclass
class GPMDSLearnConfig:
    """Keys of ``learn_gpmds`` (the GP-MDS hyper-parameters are those of :class:`.GPMDS`).

    ``od_artifact``
        artifact of the original dynamics, unless an ``od`` object is passed.
    ``length_scale``, ``signal_std``, ``noise_std``, ``min_speed``, ``identity_radius``
        numbers or "auto" (chosen from the data, see :class:`.GPMDS`).
    ``target_form``
        "auto" (2-D: "complex", 3-D: "velocity"), "complex", "angle" or "velocity" (see
        :class:`.GPMDS`).
    ``support``
        "dense" (default) or "sparse" (``speed_threshold``, ``angle_threshold``; see
        :class:`.GPMDS`).
    ``cut_width``
        a 2-D map with zeros scaled down near the curve that joins them, before the
        rollout guard, in length scales (0: tried at full strength, shrunk as a whole if
        refused; see :class:`.GPMDS`).
    ``guard_method``, ``guard_dt``
        integrator and step of the rollout guard and the held-out rollouts ("euler" at
        "auto", the demonstrations' sampling step; a task that runs the model on a plant
        sets ``guard_dt`` to the plant's control period; see :class:`.GPMDS`).
    """

    demos: str = "???"
    od_artifact: str | None = None
    length_scale: Any = "auto"
    signal_std: Any = "auto"
    noise_std: Any = "auto"
    speed_threshold: float = 0.3
    angle_threshold: float = 0.3
    min_speed: Any = "auto"
    kappa_min: float = -0.9
    kappa_max: float = 10.0
    max_support: int | None = None
    relative_to_attractor: bool = False
    identity_radius: Any = "auto"
    validate: bool = True
    target_form: str = "auto"
    support: str = "dense"
    cut_width: float = 1.0
    guard_method: str = "euler"
    guard_dt: Any = "auto"
    velocity_window: int = 7
    holdout: list[int] = field(default_factory=list)
    artifact: str = "gp_mds"
    plot: bool = True


@dataclass
class HsLearnConfig:
    """Keys of ``learn_hs``.

    ``source``
        ``"samples"`` (teacher's (s, h) file ``samples``) or ``"velocities"`` (eq. 6 on
        ``demos``, which must record ``s``, with the EMDS of ``gpmds_artifact`` unless an
        ``emds`` object is passed).
    ``grid``
        h values of the eq. 6 line search (null = 0, 0.1, ..., 1).
    ``length_scale``
        null = from the data (marginal likelihood on the signal divided by its std, so
        the fit does not depend on the signal's unit).
    """

    source: str = "samples"
    samples: str | None = None
    demos: str | None = None
    gpmds_artifact: str | None = None
    length_scale: list[float] | None = None
    signal_std: float = 1.0
    noise_std: float = 0.05
    prior_mean: float = 0.0
    optimize: bool = False
    grid: list[float] | None = None
    min_speed: float = 1e-3
    min_sensitivity: float = 0.1
    ambiguity_tol: float = 0.05
    max_residual: float = 0.5
    velocity_window: int = 7
    artifact: str = "hs"
    plot: bool = True


@dataclass
class LearnResult:
    """What a learning entry point returns.

    Attributes
    ----------
    model : the fitted model
    report : dict
        Flat JSON-able figures (errors, times, counts).
    artifact : Path or None
        JSON file of the saved model.
    figure : Path or None
        PNG of the learned field / activation.
    """

    model: Any
    report: dict[str, Any]
    artifact: Path | None = None
    figure: Path | None = None


def _plain(obj: Any) -> Any:
    if hasattr(obj, "items"):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)) or (hasattr(obj, "__iter__") and hasattr(obj, "__len__")
                                          and not isinstance(obj, (str, bytes))):
        return [_plain(v) for v in obj]
    return obj


def _config(cls, cfg: Mapping[str, Any] | Any):
    if isinstance(cfg, cls):
        values = dataclasses.asdict(cfg)
    else:
        values = _plain(cfg)
        if not isinstance(values, dict):
            raise ValueError(f"{cls.__name__}: expected a mapping, got {type(cfg).__name__}")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown keys {unknown}; known keys: {sorted(names)}")
    out = cls(**values)
    for f in dataclasses.fields(cls):
        if getattr(out, f.name) == "???":
            raise ValueError(f"{cls.__name__}: required key {f.name!r} is missing")
    return out


def _split(demos: list[Demonstration], holdout: list[int], where: str):
    bad = [i for i in holdout if not 0 <= i < len(demos)]
    if bad:
        raise ValueError(f"{where}.holdout: indices {bad} out of range 0..{len(demos) - 1}")
    train = [d for i, d in enumerate(demos) if i not in holdout]
    if not train:
        raise ValueError(f"{where}.holdout leaves no demonstration to fit")
    return train, [demos[i] for i in holdout]


def reproduction_report(field_fn, demos: list[Demonstration], attractor: np.ndarray,
                        prefix: str, window: int = 7) -> dict[str, float]:
    """Velocity error and DTW of reproductions from each demonstration's start point.

    Reproductions are integrated (RK4) with the demonstration's mean time step for as
    many steps as the demonstration has, then compared by :func:`.dtw_distance`.
    """
    if not demos:
        return {}
    X, Xdot, _ = stack_demonstrations(demos, window)
    out = {f"{prefix}_velocity_error": relative_velocity_error(field_fn, X, Xdot)}
    dtws, ends = [], []
    for d, traj in zip(demos, reproduce(field_fn, demos)):
        dtws.append(dtw_distance(traj, d.pos))
        ends.append(float(np.linalg.norm(traj[-1] - attractor)))
    out[f"{prefix}_dtw_mean"] = float(np.mean(dtws))
    out[f"{prefix}_dtw_max"] = float(np.max(dtws))
    out[f"{prefix}_final_distance_max"] = float(np.max(ends))
    return out


def _output(out_dir, name: str) -> Path:
    """``out_dir / name``, refused unless ``name`` is a plain file name (nothing written
    outside ``out_dir``)."""
    if not isinstance(name, str) or name in ("", ".", "..") or Path(name).name != name \
            or "\\" in name:
        raise ValueError(f"artifact: expected a file name, not a path, got {name!r}")
    return Path(out_dir) / name


def _save(model, out_dir, name: str) -> Path | None:
    if out_dir is None:
        return None
    return save_model(_output(out_dir, name), model)


def _figure(out_dir, name: str, draw) -> Path | None:
    if out_dir is None:
        return None
    from matplotlib.figure import Figure  # no pyplot: no backend or global state

    fig = Figure(figsize=(6, 5))
    ax = fig.subplots()
    draw(ax)
    path = _output(out_dir, name).with_name(f"{name}.png")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    return path


def _field_result(model, report: dict[str, Any], demos, train, test, attractor, c, title: str,
                  out_dir, task: str) -> LearnResult:
    """Reproduction figures on train and held-out demos, the artifact and the field plot."""
    for name, subset in (("train", train), ("test", test)):
        report.update(reproduction_report(model.predict, subset, attractor, name,
                                          c.velocity_window))
    artifact = _save(model, out_dir, c.artifact)
    figure = None
    if c.plot and model.dim == 2:
        from .plotting import plot_learned_field

        figure = _figure(out_dir, c.artifact,
                         lambda ax: plot_learned_field(ax, model, demos, title=title))
    log.info("%s: %s", task, report)
    return LearnResult(model, report, artifact, figure)


def fit_od_from_config(
    cfg: Mapping[str, Any] | ODLearnConfig, out_dir: str | Path | None = None
) -> LearnResult:
    """Fit the original dynamics (``learn_od``)."""
    c = _config(ODLearnConfig, cfg)
    demos = load_demonstrations(c.demos)
    train, test = _split(demos, c.holdout, "learn_od")
    X, Xdot, groups = stack_demonstrations(train, c.velocity_window)
    if c.method == "linear":
        model = StableLinearDS(attractor_init=c.attractor, margin=c.margin,
                               max_iter=max(c.max_iter, 1000))
    elif c.method == "seds":
        model = SEDS(n_components=c.n_components, max_components=c.max_components,
                     attractor_init=c.attractor, margin=c.margin, max_iter=c.max_iter,
                     random_state=c.seed)
    else:
        raise ValueError(f"learn_od.method must be 'linear' or 'seds', got {c.method!r}")
    t0 = time.perf_counter()
    model.fit(X, Xdot, groups)
    report: dict[str, Any] = {"method": c.method, "fit_time_s": time.perf_counter() - t0,
                              "n_points": int(X.shape[0]), "n_train_demos": len(train),
                              "n_test_demos": len(test)}
    report["margin"] = model.margin_
    report["time_scale_s"] = model.time_scale_
    if isinstance(model, SEDS):
        report["n_components"] = model.n_components_
        report["loss"] = model.loss_
        report["rate_cap"] = model.rate_cap_
    return _field_result(model, report, demos, train, test, model.attractor, c,
                         f"{c.method} OD", out_dir, "learn_od")


def fit_gpmds_from_config(
    cfg: Mapping[str, Any] | GPMDSLearnConfig,
    od: Any | None = None,
    out_dir: str | Path | None = None,
) -> LearnResult:
    """Fit GP-MDS on top of ``od`` (or the OD of ``od_artifact``) (``learn_gpmds``)."""
    c = _config(GPMDSLearnConfig, cfg)
    if od is None:
        if c.od_artifact is None:
            raise ValueError("learn_gpmds: give an od object or the key 'od_artifact'")
        od = load_model(c.od_artifact)
    demos = load_demonstrations(c.demos)
    train, test = _split(demos, c.holdout, "learn_gpmds")
    X, Xdot, groups = stack_demonstrations(train, c.velocity_window)
    hp = {k: getattr(c, k) for k in GPMDS(od).hyperparameters()}
    model = GPMDS(od, **hp)
    t0 = time.perf_counter()
    model.fit(X, Xdot, groups)
    report: dict[str, Any] = {"fit_time_s": time.perf_counter() - t0,
                              "n_points": int(X.shape[0]), "n_support": model.n_support_,
                              "n_skipped": model.n_skipped_}
    fitted = model.fitted_values()
    validation = fitted.pop("validation")
    report.update(fitted)
    report["validation_od_velocity_error"] = validation.get("od_velocity_error")
    report["validation_chosen"] = validation.get("chosen")
    # the factor a kept map was shrunk by toward the OD (1: full strength; None: no map)
    report["validation_output_scale"] = validation.get("output_scale")
    # The OD alone, side by side with the reshaped system (never-worse check).
    for name, subset in (("train", train), ("test", test)):
        report.update(reproduction_report(od, subset, od.attractor, f"od_{name}",
                                          c.velocity_window))
    return _field_result(model, report, demos, train, test, od.attractor, c, "GP-MDS",
                         out_dir, "learn_gpmds")


def fit_hs_from_config(
    cfg: Mapping[str, Any] | HsLearnConfig,
    emds: EMDS | None = None,
    out_dir: str | Path | None = None,
) -> LearnResult:
    """Fit h_s(s) from teacher samples or from demonstrated velocities (``learn_hs``)."""
    c = _config(HsLearnConfig, cfg)
    if c.length_scale is None:
        ls = "auto"
    else:
        ls = c.length_scale[0] if len(c.length_scale) == 1 else list(c.length_scale)
    gp_kwargs = dict(length_scale=ls, signal_std=c.signal_std, noise_std=c.noise_std,
                     prior_mean=c.prior_mean, optimize=c.optimize)
    report: dict[str, Any] = {"source": c.source}
    t0 = time.perf_counter()
    if c.source == "samples":
        if c.samples is None:
            raise ValueError("learn_hs: source 'samples' needs the key 'samples' (a file)")
        S, H = load_activation_samples(c.samples)
        model = fit_activation_from_samples(S, H, **gp_kwargs)
    elif c.source == "velocities":
        if c.demos is None:
            raise ValueError("learn_hs: source 'velocities' needs the key 'demos'")
        if emds is None:
            if c.gpmds_artifact is None:
                raise ValueError("learn_hs: source 'velocities' needs an emds object or "
                                 "the key 'gpmds_artifact'")
            emds = load_model(c.gpmds_artifact, "gp_mds").as_emds()
        demos = load_demonstrations(c.demos)
        if demos[0].s is None:
            raise ValueError(f"learn_hs: demonstrations {c.demos} record no signal 's' "
                             "(npz array 's' or CSV columns s0..)")
        X, Xdot, _ = stack_demonstrations(demos, c.velocity_window)
        S_all = np.concatenate([d.s for d in demos])
        model, est = fit_activation_from_velocities(
            emds, X, Xdot, S_all, grid=None if c.grid is None else np.asarray(c.grid),
            estimate_kwargs=dict(min_speed=c.min_speed, min_sensitivity=c.min_sensitivity,
                                 ambiguity_tol=c.ambiguity_tol, max_residual=c.max_residual),
            **gp_kwargs,
        )
        S, H = S_all[est.valid], est.h[est.valid]
        report.update({f"skipped_{k}": v for k, v in est.counts().items() if k != "ok"})
        report["n_estimated"] = int(est.valid.sum())
    else:
        raise ValueError(f"learn_hs.source must be 'samples' or 'velocities', got {c.source!r}")
    report["fit_time_s"] = time.perf_counter() - t0
    report["n_samples"] = int(S.shape[0])
    report["signal_dim"] = int(S.shape[1])
    report["train_rmse"] = float(np.sqrt(np.mean((model.predict(S) - H) ** 2)))
    for k, v in model.fitted_hyperparameters().items():  # the values chosen, for the run log
        report[f"{k}_fitted"] = v
    artifact = _save(model, out_dir, c.artifact)
    figure = None
    if c.plot and S.shape[1] <= 2:
        from .plotting import plot_activation

        figure = _figure(out_dir, c.artifact, lambda ax: plot_activation(ax, model, (S, H)))
    log.info("learn_hs: %s", report)
    return LearnResult(model, report, artifact, figure)


# -- factories for config ``_target_`` entries (each returns the model itself) -------------
def fit_od(**cfg: Any) -> Any:
    """Fit an OD at task start from ``learn_od`` keys (no files written); returns the model."""
    return fit_od_from_config({"plot": False, **cfg}).model


def load_od(path: str) -> Any:
    """An OD (``stable_linear_ds``, ``seds`` or ``linear_ds``) from its artifact."""
    model = load_model(path)
    if not (hasattr(model, "attractor") and callable(model) and hasattr(model, "dim")):
        raise ValueError(f"artifact {path} holds a {type(model).__name__}, not original dynamics")
    return model


def load_gpmds_modulation(path: str, identity_radius: float | None = None):
    """The :class:`emds_lab.ds.Modulation` of a GP-MDS artifact (its kappa clamp kept).

    ``identity_radius`` None: the identity ball fitted with the map (local stability).

    The artifact also holds the OD the map was learned on (``load_model(path).od``):
    use that OD in the same task, the reshaping is only meaningful on top of it.
    """
    return load_model(path, "gp_mds").modulation(identity_radius)


def load_activation(path: str):
    """A GP activation model h_s from its artifact."""
    return load_model(path, "gp_activation")
