"""Weighted statistics of a particle set over planar poses (x, y, yaw).

Pure numpy helpers used by the particle filter to turn particles and weights
into an :class:`emds_lab.types.Belief`: the weighted mean (circular mean for
yaw), the weighted covariance with yaw residuals wrapped to [-pi, pi], and the
effective sample size.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from emds_lab.types import Belief


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Wrap angles to [-pi, pi).

    Parameters
    ----------
    angle : array, any shape, or float
        Angles in radians.

    Returns
    -------
    wrapped : array, same shape as ``angle``
    """
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def normalize_log_weights(log_weights: np.ndarray) -> np.ndarray:
    """Exponentiate and normalise log weights without overflow.

    Parameters
    ----------
    log_weights : array, shape (n_particles,)

    Returns
    -------
    weights : array, shape (n_particles,)
        Non-negative, sum to 1.
    """
    shifted = log_weights - np.max(log_weights)
    weights = np.exp(shifted)
    return weights / weights.sum()


def effective_sample_size(weights: np.ndarray) -> float:
    """Kish's effective sample size ``1 / sum(w_i^2)`` of normalised weights.

    Parameters
    ----------
    weights : array, shape (n_particles,)
        Normalised weights.

    Returns
    -------
    ess : float
        Between 1 (one particle holds all weight) and n_particles (uniform).
    """
    return float(1.0 / np.dot(weights, weights))


def weighted_pose_stats(
    particles: np.ndarray, weights: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Weighted mean and covariance of planar poses.

    The yaw mean is the circular mean ``atan2(sum w sin(yaw), sum w cos(yaw))``;
    the covariance uses the residuals ``(x - mx, y - my, wrap(yaw - myaw))``:
    ``C = sum_i w_i r_i r_i^T`` (the biased, weight-normalised estimator).

    Parameters
    ----------
    particles : array, shape (n_particles, d)
        Columns x [m], y [m], yaw [rad], and for d = 4 dz [m].
    weights : array, shape (n_particles,)
        Normalised weights.

    Returns
    -------
    mean : array, shape (d,)
    covariance : array, shape (d, d)
    """
    mean = weights @ particles
    mean[2] = np.arctan2(weights @ np.sin(particles[:, 2]), weights @ np.cos(particles[:, 2]))
    residual = particles - mean
    residual[:, 2] = wrap_angle(residual[:, 2])
    covariance = (residual * weights[:, None]).T @ residual
    return mean, covariance


def make_belief(
    particles: np.ndarray,
    weights: np.ndarray,
    updated: bool,
    extra: dict[str, Any] | None = None,
) -> Belief:
    """Build a :class:`~emds_lab.types.Belief` from copies of particles and weights.

    Parameters
    ----------
    particles : array, shape (n_particles, d)
    weights : array, shape (n_particles,)
        Normalised weights.
    updated : bool
        Whether a measurement update ran on this step.
    extra : dict, optional
        Filter diagnostics (``ess``, ``n_evaluated``, ``update_s``, ...).

    Returns
    -------
    belief : Belief
    """
    mean, covariance = weighted_pose_stats(particles, weights)
    return Belief(
        particles=particles.copy(),
        weights=weights.copy(),
        mean=mean,
        covariance=covariance,
        updated=updated,
        extra=dict(extra or {}),
    )
