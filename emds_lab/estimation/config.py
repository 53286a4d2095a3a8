"""Hyper-parameters of the particle filter (the ``estimator`` config group)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # imported when used: the config schemas read this module at start-up
    import numpy as np


@dataclass
class ParticleFilterConfig:
    """Hyper-parameters of :class:`ParticleFilter`.

    Attributes
    ----------
    n_particles : int
    nominal_xy : tuple of 2 floats
        Centre of the prior box on the table (m, world frame).
    nominal_yaw : float
        Centre of the prior yaw range (rad).
    prior_half_extent : tuple of 3 floats
        Half widths of the uniform prior in x (m), y (m), yaw (rad); the paper's
        trials draw the true pose from the same box.
    update_period_s : float
        Time between measurement updates (s). The paper ran at about 3 Hz;
        the default 5 Hz keeps the filter at about a tenth of a 10x-real-time
        trial's budget with the hand at the object (see ``emds_lab.bench.pf``).
    ess_threshold : float
        Resample when ESS < ess_threshold * n_particles (0 < value <= 1).
    resampler : {"systematic", "stratified"}
    roughening_std : tuple of 3 floats
        Std of the Gaussian noise added to x (m), y (m), yaw (rad) after resampling.
    min_force : float
        Sensed contacts below this normal force (N) are ignored.
    ignore_contacts_below_z : float or None
        Sensed contacts below this height (m), e.g. on the table top, are ignored.
    move_steps : int
        Metropolis-Hastings move steps after each resampling (0: roughening
        only). Each costs one more evaluation of all particles; it lets the
        few survivors of a sharp contact likelihood climb towards poses that
        explain the contact, instead of collapsing onto a wrong mode.
    move_std : tuple of 3 floats
        Std of the random-walk proposal in x (m), y (m), yaw (rad).
    recovery_log_likelihood : float
        When a contact is sensed and the best particle's log-likelihood is
        below this, the filter has lost the object (every particle's pose
        contradicts the contact): part of the particles is re-seeded from
        prior poses that explain it (see ``recovery_*``). The floor of one
        unexplained contact link is about -20 with the default likelihood.
    recovery_fraction : float
        Share of the particles replaced in a recovery (0 disables recovery).
    recovery_candidates : int
        Prior poses scored to choose the re-seeded particles.
    reseed_ess : float
        When a contact is sensed and the effective sample size after the weight update falls
        below ``reseed_ess * n_particles``, the few survivors are a bottleneck: they sit at
        arbitrary places along any direction the contact does not observe (along a drill's
        body), and resampling would copy them. Part of the particles
        (``recovery_fraction``) is then re-seeded as in a recovery, from prior poses that
        explain the contact, so the belief keeps the whole set of poses the touch allows
        (sensor resetting, Lenser & Veloso 2000). 0 disables it.
    static_joint_tol : float
        Skip a due update when no joint moved more than this (rad) since the
        last fused one and the same links sense contact: the measurement would
        be the same, and fusing it again would only make the filter
        over-confident (and cost a full update). Negative: never skip.
    pose_dof : {3, 4}
        3: particles are ``(x, y, yaw)`` on the table top. 4: ``(x, y, yaw, dz)``,
        the object frame ``dz`` above the table (the study option
        ``estimator=particle_filter_4dof``); the ``dz_*`` keys then apply.
    dz_half_extent : float
        Half width of the uniform prior of ``dz`` (m), centred on 0.
    dz_roughening_std, dz_move_std : float
        Roughening and move-proposal std of ``dz`` (m).
    likelihood : LikelihoodParams
        (a dict of its keys is converted; the default: its defaults)
    """

    n_particles: int = 300
    nominal_xy: tuple[float, float] = (0.0, 0.0)
    nominal_yaw: float = 0.0
    prior_half_extent: tuple[float, float, float] = (0.1, 0.1, math.pi / 2)
    update_period_s: float = 0.2
    ess_threshold: float = 0.5
    resampler: str = "systematic"
    roughening_std: tuple[float, float, float] = (0.002, 0.002, 0.02)
    min_force: float = 0.0
    ignore_contacts_below_z: float | None = None
    static_joint_tol: float = 1e-4
    move_steps: int = 1
    move_std: tuple[float, float, float] = (0.005, 0.005, 0.05)
    recovery_log_likelihood: float = -10.0
    recovery_fraction: float = 0.5
    recovery_candidates: int = 3000
    reseed_ess: float = 0.0
    pose_dof: int = 3
    dz_half_extent: float = 0.02
    dz_roughening_std: float = 0.001
    dz_move_std: float = 0.0025
    # Any, not LikelihoodParams: the hint must resolve without importing the likelihood (the
    # config schemas read this class's hints at start-up and type every other key by them)
    likelihood: Any = field(default_factory=dict)

    def pose_vector(self, planar: tuple[float, float, float], dz: float) -> np.ndarray:
        """``planar`` (x, y, yaw), plus ``dz`` when ``pose_dof`` is 4; shape (pose_dof,)."""
        import numpy as np

        values = [float(v) for v in planar] + ([float(dz)] if self.pose_dof == 4 else [])
        return np.asarray(values)

    def __post_init__(self) -> None:
        if isinstance(self.likelihood, dict):
            from emds_lab.estimation.likelihood import LikelihoodParams

            self.likelihood = LikelihoodParams(**self.likelihood)
        if int(self.n_particles) < 1:
            raise ValueError(f"estimator.n_particles must be >= 1, got {self.n_particles!r}")
        if len(self.nominal_xy) != 2:
            raise ValueError(f"estimator.nominal_xy must be (x, y), got {self.nominal_xy!r}")
        if self.pose_dof not in (3, 4):
            raise ValueError(f"estimator.pose_dof must be 3 or 4, got {self.pose_dof!r}")
        for key in ("dz_half_extent", "dz_roughening_std", "dz_move_std"):
            if not getattr(self, key) >= 0.0:
                raise ValueError(f"estimator.{key} must be >= 0 m, got {getattr(self, key)!r}")
        if int(self.move_steps) < 0:
            raise ValueError(f"estimator.move_steps must be >= 0, got {self.move_steps!r}")
        for key in ("prior_half_extent", "roughening_std", "move_std"):
            value = getattr(self, key)
            if len(value) != 3 or min(value) < 0.0:
                raise ValueError(
                    f"estimator.{key} must be 3 values >= 0 (x, y, yaw), got {value!r}"
                )
        if not 0.0 <= self.recovery_fraction <= 1.0:
            raise ValueError(
                f"estimator.recovery_fraction must be in [0, 1], got {self.recovery_fraction!r}"
            )
        if not 0.0 <= self.reseed_ess <= 1.0:
            raise ValueError(f"estimator.reseed_ess must be in [0, 1], got {self.reseed_ess!r}")
        if int(self.recovery_candidates) < 1:
            raise ValueError(
                f"estimator.recovery_candidates must be >= 1, got {self.recovery_candidates!r}"
            )
        if not 0.0 < self.ess_threshold <= 1.0:
            raise ValueError(
                f"estimator.ess_threshold must be in (0, 1], got {self.ess_threshold!r}"
            )
        if self.update_period_s < 0.0:
            raise ValueError(
                f"estimator.update_period_s must be >= 0, got {self.update_period_s!r}"
            )
        from emds_lab.estimation.resampling import RESAMPLERS  # (imports filterpy)

        if self.resampler not in RESAMPLERS:
            raise ValueError(
                f"estimator.resampler={self.resampler!r}; expected one of {sorted(RESAMPLERS)}"
            )
