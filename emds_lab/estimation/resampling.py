"""Deterministic resampling with filterpy's resamplers.

filterpy's ``systematic_resample`` and ``stratified_resample`` draw their
uniform numbers from numpy's *global* ``RandomState`` (``numpy.random.random``).
The project allows randomness only from an explicit ``numpy.random.Generator``,
so :func:`resample_indices` seeds a temporary global state from the filter's
own Generator, calls the resampler, and restores the previous global state in
a ``finally`` block. The result depends only on the Generator (same seed ->
same indices) and the caller's global RNG state is left exactly as it was.
This is not thread-safe (the global state is process-wide): do not run two
filters' resampling steps concurrently in threads of one process.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: Resampler names and their filterpy functions (imported on first use: filterpy imports
#: scipy.stats, about 1 s, which a config error or ``--help`` should not wait for).
RESAMPLERS: dict[str, str] = {
    "systematic": "systematic_resample",
    "stratified": "stratified_resample",
}


def _resampler(method: str) -> Callable[[np.ndarray], np.ndarray]:
    from filterpy import monte_carlo

    return getattr(monte_carlo, RESAMPLERS[method])

# filterpy's loops index cumsum(weights)[j] until it exceeds a position < 1; if
# round-off leaves cumsum[-1] slightly below 1 they run past the end. Inflating
# the weights by this factor keeps cumsum[-1] >= 1 (bias ~1e-10, negligible).
_ROUND_OFF_GUARD = 1.0 + 1e-10


def resample_indices(weights: np.ndarray, method: str, rng: np.random.Generator) -> np.ndarray:
    """Indices of the particles kept by a resampling step.

    Parameters
    ----------
    weights : array, shape (n_particles,)
        Normalised weights.
    method : {"systematic", "stratified"}
        filterpy resampler.
    rng : numpy.random.Generator
        Source of the seed for the temporary global state.

    Returns
    -------
    indices : array of int, shape (n_particles,)
    """
    try:
        resampler = _resampler(method)
    except KeyError:
        raise ValueError(
            f"resampler={method!r} is not known; expected one of {sorted(RESAMPLERS)}"
        ) from None
    seed = int(rng.integers(0, 2**32 - 1, dtype=np.uint64))
    saved = np.random.get_state()
    try:
        np.random.seed(seed)
        indices = resampler(np.asarray(weights, dtype=float) * _ROUND_OFF_GUARD)
    finally:
        np.random.set_state(saved)
    return np.asarray(indices, dtype=np.intp)
