"""Particle filter over an object's planar pose (x, y, yaw) from tactile contacts.

With ``pose_dof=4`` the particles are (x, y, yaw, dz): the height of the object
frame above the table is estimated too.

The object is static, so there is no motion model: each measurement update
multiplies the weights by the tactile likelihood
(:mod:`emds_lab.estimation.likelihood`) of virtual measurements predicted by a
:class:`~emds_lab.estimation.measurement.MeasurementModel` (the cloned
PyBullet world); when the effective sample size falls below
``ess_threshold * n_particles`` the particles are resampled (systematic or
stratified, driven by the filter's Generator), roughened with Gaussian noise, and
moved by a few Metropolis-Hastings steps under the latest likelihood
(resample-move, Gilks & Berzuini 2001).
"""

from __future__ import annotations

import logging
import time

import numpy as np

from emds_lab.estimation.belief import (
    effective_sample_size,
    make_belief,
    normalize_log_weights,
    wrap_angle,
)
from emds_lab.estimation.config import ParticleFilterConfig
from emds_lab.estimation.likelihood import log_likelihood, needed_range
from emds_lab.estimation.measurement import MeasurementModel, ObservedLinks, aggregate_contacts
from emds_lab.estimation.rejuvenation import PoseBox, metropolis_move, reseed
from emds_lab.estimation.resampling import resample_indices
from emds_lab.types import Belief, Observation

__all__ = ["ParticleFilter", "ParticleFilterConfig"]

logger = logging.getLogger(__name__)


class ParticleFilter:
    """Particle filter over (x, y, yaw) implementing :class:`emds_lab.types.Estimator`.

    Parameters
    ----------
    config : ParticleFilterConfig
    model : MeasurementModel
        Predicts contacts per particle (e.g. :class:`emds_lab.sim.clone.CloneWorld`).
    rng : numpy.random.Generator
        The only source of randomness (prior draw, resampling, roughening, moves).

    Notes
    -----
    :meth:`update` reads ``observation.contacts`` and ``observation.extra["q"]``
    (all robot joint positions, to sync the model). It runs a measurement
    update when ``update_period_s`` has elapsed since the last one (always on
    the first call) and the robot moved or its contact pattern changed since
    the last fused measurement (``static_joint_tol``); otherwise it returns
    the current belief with ``updated=False``.

    ``Belief.extra`` holds ``ess`` (after the weight update, before any
    resampling), ``n_evaluated`` (particle evaluations that needed a
    collision query, moves included), ``n_moved`` (accepted moves),
    ``update_s`` (wall time of the update), ``resampled``, ``recovered``
    (re-seeded: a lost filter, ``recovery_*``, or a bottleneck, ``reseed_ess``) and
    ``n_contacts`` (links sensing contact).
    """

    def __init__(
        self, config: ParticleFilterConfig, model: MeasurementModel, rng: np.random.Generator
    ) -> None:
        self.config = config
        self.model = model
        self.rng = rng
        self.particles_ = np.zeros((0, config.pose_dof))
        self.weights_ = np.zeros(0)
        self.last_update_t_: float | None = None
        self.belief_: Belief | None = None
        self._last_fused: tuple[np.ndarray, np.ndarray] | None = None
        self.n_evaluated_ = 0
        self.n_moved_ = 0

    def reset(self) -> Belief:
        """Draw the particles from the uniform prior box; uniform weights.

        Returns
        -------
        belief : Belief
            ``updated`` is False.
        """
        n = int(self.config.n_particles)
        self.particles_ = self._prior_box().draw(self.rng, n)
        self.weights_ = np.full(n, 1.0 / n)
        self.last_update_t_ = None
        self._last_fused = None
        self.belief_ = make_belief(
            self.particles_, self.weights_, updated=False,
            extra={"ess": float(n), "n_evaluated": 0, "n_moved": 0, "update_s": 0.0,
                   "resampled": False, "recovered": False, "n_contacts": 0},
        )
        return self.belief_

    def update(self, observation: Observation) -> Belief:
        """Fuse one observation if an update is due.

        Parameters
        ----------
        observation : Observation
            Needs ``contacts`` and ``extra["q"]``, shape (n_joints,).

        Returns
        -------
        belief : Belief
        """
        if self.belief_ is None:
            self.reset()
        cfg = self.config
        due = (
            self.last_update_t_ is None
            or observation.t - self.last_update_t_ >= cfg.update_period_s - 1e-9
        )
        if not due:
            return self._unchanged()
        if "q" not in observation.extra:
            raise KeyError(
                "ParticleFilter.update needs observation.extra['q'] (all robot joint "
                "positions, to sync the cloned world); the plant did not provide it"
            )
        start = time.perf_counter()
        q = np.asarray(observation.extra["q"], dtype=float)
        observed = aggregate_contacts(
            observation.contacts, self.model.link_names, cfg.min_force, cfg.ignore_contacts_below_z
        )
        if self._is_static(q, observed.in_contact):
            self.last_update_t_ = float(observation.t)
            return self._unchanged()
        self.model.sync(q)
        self.n_evaluated_ = 0
        self.n_moved_ = 0
        log_l = self._score(self.particles_, observed)
        self.weights_ = normalize_log_weights(np.log(np.maximum(self.weights_, 1e-300)) + log_l)
        ess = effective_sample_size(self.weights_)
        lost = self._needs_recovery(log_l, observed)
        recovered = (lost or self._bottleneck(ess, observed)) and \
            self._recover(log_l, observed, require_better=lost)
        resampled = recovered or ess < cfg.ess_threshold * len(self.weights_)
        if resampled and not recovered:
            self._resample_and_roughen(observed)
        self.last_update_t_ = float(observation.t)
        self._last_fused = (q.copy(), observed.in_contact.copy())
        extra = {
            "ess": ess,
            "n_evaluated": self.n_evaluated_,
            "n_moved": self.n_moved_,
            "update_s": time.perf_counter() - start,
            "resampled": bool(resampled),
            "recovered": bool(recovered),
            "n_contacts": int(np.count_nonzero(observed.in_contact)),
        }
        self.belief_ = make_belief(self.particles_, self.weights_, updated=True, extra=extra)
        return self.belief_

    def _is_static(self, q: np.ndarray, in_contact: np.ndarray) -> bool:
        """Same configuration and contact pattern as the last fused measurement."""
        if self._last_fused is None or self.config.static_joint_tol < 0.0:
            return False
        last_q, last_contact = self._last_fused
        return (
            last_q.shape == q.shape
            and float(np.max(np.abs(q - last_q), initial=0.0)) <= self.config.static_joint_tol
            and np.array_equal(last_contact, in_contact)
        )

    def _unchanged(self) -> Belief:
        """The current belief, flagged as not updated on this step."""
        if self.belief_.updated:
            self.belief_ = make_belief(self.particles_, self.weights_, False, self.belief_.extra)
        return self.belief_

    def _needs_recovery(self, log_l: np.ndarray, observed: ObservedLinks) -> bool:
        """A sensed contact that no particle explains: the filter has lost the object."""
        cfg = self.config
        return (
            cfg.recovery_fraction > 0.0
            and bool(observed.in_contact.any())
            and float(log_l.max()) < cfg.recovery_log_likelihood
        )

    def _bottleneck(self, ess: float, observed: ObservedLinks) -> bool:
        """A sensed contact that only a few particles explain (``reseed_ess``)."""
        cfg = self.config
        return (
            cfg.reseed_ess > 0.0
            and cfg.recovery_fraction > 0.0
            and bool(observed.in_contact.any())
            and ess < cfg.reseed_ess * len(self.weights_)
        )

    def _recover(self, log_l: np.ndarray, observed: ObservedLinks,
                 require_better: bool = True) -> bool:
        """Re-seed part of the particles from prior poses that explain the contact.

        ``recovery_candidates`` poses drawn from the prior box are scored on
        the current observation; ``recovery_fraction * n`` of them, drawn in
        proportion to that likelihood, replace as many particles (the rest are
        resampled from the current weights); then roughening and moves as
        after a resampling, and uniform weights. With ``require_better`` (a lost filter)
        it returns False and changes nothing when no candidate explains the observation
        better than the particles do; a bottleneck re-seeds in any case.
        """
        cfg = self.config
        candidates = self._prior_box().draw(self.rng, int(cfg.recovery_candidates))
        candidate_log_l = self._score(candidates, observed)
        if require_better and candidate_log_l.max() <= log_l.max():
            return False
        # a recovery is news; a bottleneck happens at about every first touch
        logger.log(logging.INFO if require_better else logging.DEBUG,
                   "particle filter %s: best log-likelihood %.1f -> %.1f",
                   "recovery" if require_better else "re-seeding at a bottleneck",
                   float(log_l.max()), float(candidate_log_l.max()))
        mixed = reseed(self.particles_, self.weights_, candidates, candidate_log_l,
                       cfg.recovery_fraction, self.rng)
        self._roughen_and_move(mixed, observed)
        return True

    def _resample_and_roughen(self, observed: ObservedLinks) -> None:
        indices = resample_indices(self.weights_, self.config.resampler, self.rng)
        self._roughen_and_move(self.particles_[indices], observed)

    def _roughen_and_move(self, particles: np.ndarray, observed: ObservedLinks) -> None:
        """Roughening noise, Metropolis-Hastings moves, uniform weights."""
        cfg = self.config
        n = len(particles)
        std = cfg.pose_vector(cfg.roughening_std, cfg.dz_roughening_std)
        particles = particles + self.rng.normal(size=(n, len(std))) * std
        particles[:, 2] = wrap_angle(particles[:, 2])
        if cfg.move_steps > 0:
            particles, accepted = metropolis_move(
                particles, lambda x: self._score(x, observed), self.rng,
                cfg.pose_vector(cfg.move_std, cfg.dz_move_std), self._prior_box(),
                int(cfg.move_steps),
            )
            self.n_moved_ += accepted
        self.particles_ = particles
        self.weights_ = np.full(n, 1.0 / n)

    def _prior_box(self) -> PoseBox:
        cfg = self.config
        return PoseBox(
            centre=cfg.pose_vector((cfg.nominal_xy[0], cfg.nominal_xy[1], cfg.nominal_yaw), 0.0),
            half=cfg.pose_vector(cfg.prior_half_extent, cfg.dz_half_extent),
        )

    def _score(self, particles: np.ndarray, observed: ObservedLinks) -> np.ndarray:
        """Log-likelihood of the current observation (the model is already synced)."""
        saturate, reach = needed_range(observed, self.config.likelihood,
                                       self.model.query_distance)
        predicted = self.model.measure(particles, reach, saturate)
        self.n_evaluated_ += predicted.n_evaluated
        return log_likelihood(
            predicted, observed, self.config.likelihood, self.model.query_distance
        )
