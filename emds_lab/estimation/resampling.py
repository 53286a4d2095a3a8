"""Low-variance resampling driven by the run's own ``numpy.random.Generator``.

The two resamplers are filterpy's ``systematic_resample`` and
``stratified_resample`` (Douc & Cappe 2005), written out here so that their
uniform numbers come from the filter's Generator: filterpy draws them from
numpy's *global* ``RandomState``, which the project does not use (and which
would have to be seeded and restored around every call). Given the same
uniform numbers both give exactly filterpy's indices
(``tests/estimation/test_belief_resampling.py`` checks this against filterpy).

* systematic: one uniform ``u``, positions ``(u + k) / n``, ``k = 0..n-1``;
* stratified: one uniform per stratum, positions ``(u_k + k) / n``.

Each position picks the first particle whose cumulative weight exceeds it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def systematic_positions(n: int, rng: np.random.Generator) -> np.ndarray:
    """Positions ``(u + k) / n`` with one uniform ``u``; shape (n,)."""
    return (rng.random() + np.arange(n)) / n


def stratified_positions(n: int, rng: np.random.Generator) -> np.ndarray:
    """Positions ``(u_k + k) / n`` with one uniform per stratum; shape (n,)."""
    return (rng.random(n) + np.arange(n)) / n


RESAMPLERS: dict[str, Callable[[int, np.random.Generator], np.ndarray]] = {
    "systematic": systematic_positions,
    "stratified": stratified_positions,
}


def indices_at(weights: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """For each position in [0, 1), the first particle whose cumulative weight exceeds it.

    Parameters
    ----------
    weights : array, shape (n_particles,)
        Normalised weights.
    positions : array, shape (m,)
        Sorted positions in [0, 1).

    Returns
    -------
    indices : array of int, shape (m,)
        In ``[0, n_particles)`` even if round-off leaves ``sum(weights)`` below 1.
    """
    cumulative = np.cumsum(np.asarray(weights, dtype=float))
    indices = np.searchsorted(cumulative, positions, side="right")
    return np.minimum(indices, len(cumulative) - 1).astype(np.intp)


def resample_indices(weights: np.ndarray, method: str, rng: np.random.Generator) -> np.ndarray:
    """Indices of the particles kept by a resampling step.

    Parameters
    ----------
    weights : array, shape (n_particles,)
        Normalised weights.
    method : {"systematic", "stratified"}
    rng : numpy.random.Generator
        The only source of randomness (numpy's global state is not touched).

    Returns
    -------
    indices : array of int, shape (n_particles,)
    """
    try:
        positions = RESAMPLERS[method]
    except KeyError:
        raise ValueError(
            f"resampler={method!r} is not known; expected one of {sorted(RESAMPLERS)}"
        ) from None
    return indices_at(weights, positions(len(weights), rng))
