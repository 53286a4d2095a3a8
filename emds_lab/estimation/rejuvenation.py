"""Keeping a particle set alive: prior draws, Metropolis-Hastings moves, re-seeding.

Pure numpy steps used by :class:`~emds_lab.estimation.particle_filter.ParticleFilter`
after resampling. ``score`` is any function mapping particles, shape (n, 3),
to the log-likelihood of the current observation, shape (n,); a 4-DOF filter's
particles are (n, 4) = (x, y, yaw, dz).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from emds_lab.estimation.belief import normalize_log_weights, wrap_angle

Score = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class PoseBox:
    """A uniform box over (x, y, yaw) or (x, y, yaw, dz): centre and half widths.

    Attributes
    ----------
    centre : array, shape (d,)
    half : array, shape (d,)
    """

    centre: np.ndarray
    half: np.ndarray

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """n poses uniform in the box, shape (n, d), yaw (column 2) wrapped to [-pi, pi)."""
        particles = self.centre + rng.uniform(-1.0, 1.0, size=(n, len(self.centre))) * self.half
        particles[:, 2] = wrap_angle(particles[:, 2])
        return particles

    def contains(self, particles: np.ndarray) -> np.ndarray:
        """Mask, shape (n,), of the poses inside the box (yaw difference wrapped)."""
        offset = particles - self.centre
        offset[:, 2] = wrap_angle(offset[:, 2])
        return np.all(np.abs(offset) <= self.half, axis=1)


def metropolis_move(
    particles: np.ndarray,
    score: Score,
    rng: np.random.Generator,
    step_std: np.ndarray,
    box: PoseBox,
    n_steps: int,
) -> tuple[np.ndarray, int]:
    """Random-walk Metropolis-Hastings moves under the current observation.

    Each step proposes ``x' = x + N(0, diag(step_std^2))`` and accepts with
    probability ``min(1, l(x') / l(x))``, rejecting proposals outside the
    prior box (zero prior density). Only the latest observation is scored:
    earlier ones are represented by where the particles already are, so this
    is the usual approximate move step of resample-move filters.

    Parameters
    ----------
    particles : array, shape (n, 3)
    score : callable
        Log-likelihood of the current observation, (n, 3) -> (n,).
    rng : numpy.random.Generator
    step_std : array, shape (3,)
    box : PoseBox
    n_steps : int

    Returns
    -------
    particles : array, shape (n, 3)
        A new array.
    n_accepted : int
        Accepted moves over all steps.
    """
    particles = particles.copy()
    n = len(particles)
    current = score(particles)
    accepted_total = 0
    for _ in range(n_steps):
        proposal = particles + rng.normal(size=particles.shape) * step_std
        proposal[:, 2] = wrap_angle(proposal[:, 2])
        inside = box.contains(proposal)
        candidate = score(proposal)
        accept = inside & (np.log(rng.uniform(size=n)) < candidate - current)
        particles[accept] = proposal[accept]
        current[accept] = candidate[accept]
        accepted_total += int(np.count_nonzero(accept))
    return particles, accepted_total


def reseed(
    particles: np.ndarray,
    weights: np.ndarray,
    candidates: np.ndarray,
    candidate_log_l: np.ndarray,
    fraction: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """Mix resampled particles with candidates drawn by their likelihood.

    ``round(fraction * n)`` candidates are drawn with probability proportional
    to ``exp(candidate_log_l)``, the other particles are drawn from the current
    ``weights``; the result is meant to carry uniform weights.

    Parameters
    ----------
    particles : array, shape (n, 3)
    weights : array, shape (n,)
        Normalised.
    candidates : array, shape (m, 3)
    candidate_log_l : array, shape (m,)
    fraction : float
        In [0, 1].
    rng : numpy.random.Generator

    Returns
    -------
    particles : array, shape (n, 3)
    """
    n = len(particles)
    n_new = int(round(fraction * n))
    fresh = rng.choice(len(candidates), size=n_new, p=normalize_log_weights(candidate_log_l))
    kept = rng.choice(n, size=n - n_new, p=weights)
    return np.concatenate([particles[kept], candidates[fresh]])
