"""The statistics of the results page: capped times, restricted means and the tests.

A time is reported two ways: averaged over the trials that got there, and as the
restricted mean over all trials, a trial that did not get there within the paper's 30-s
trial counted at 30 s (:func:`restricted_mean`; the mean over the arrivals alone drops the
slow trials, and more of them in the slower condition). The Mann-Whitney U test
(two-sided, :func:`mann_whitney`) compares the times with the same 30 s for a trial that
never got there; success rates are compared with Fisher's exact test (:func:`fisher`).
"""

from __future__ import annotations

import logging

import numpy as np

from emds_lab.sweep.runs import Run

log = logging.getLogger(__name__)

#: The length of a trial of the paper's experiments (s): the cap of a time never reached.
TRIAL_DURATION = 30.0


def metric_value(r: Run, metric: str) -> float | None:
    """A run's metric as a finite float, or None; anything else is a ValueError naming the
    file, the key and the value (a hand-edited or foreign metrics.json)."""
    v = r.metrics.get(metric)
    if v is None:
        return None
    try:
        x = float(v) if not isinstance(v, bool) else None
    except (TypeError, ValueError):
        x = None
    if x is None or not np.isfinite(x):
        raise ValueError(f"{r.path / 'metrics.json'}: {metric}={v!r}; expected a finite "
                         "number or null")
    return x


def metric_values(runs: list[Run], metric: str) -> np.ndarray:
    got = [metric_value(r, metric) for r in runs]
    return np.array([x for x in got if x is not None], dtype=float)


def capped(times: list[float | None], limit: float = TRIAL_DURATION) -> np.ndarray:
    """Times capped at ``limit``, ``limit`` for a time that is None (never got there)."""
    return np.array([limit if t is None else min(float(t), limit) for t in times], dtype=float)


def censored(runs: list[Run], metric: str, limit: float = TRIAL_DURATION) -> np.ndarray:
    """Each run's time, ``limit`` for a run that did not get there (:func:`capped`).

    A run stopped before ``limit`` without getting there (``task.stop_after_grasp``) is
    counted as not getting there within ``limit`` either: a warning says how many."""
    early = [r for r in runs if metric_value(r, metric) is None
             and (metric_value(r, "duration") or limit) < limit - 0.05]
    if early:
        log.warning("%d run(s) stopped before %.0f s without a %s (e.g. %s): counted as not "
                    "getting there within %.0f s", len(early), limit, metric, early[0].path.name,
                    limit)
    return capped([metric_value(r, metric) for r in runs], limit)


def restricted_mean(runs: list[Run], metric: str, limit: float = TRIAL_DURATION) -> float | None:
    """The mean of min(time, ``limit``) over all runs, ``limit`` for a run that never got
    there: the restricted mean time of survival analysis, at the trial's length.

    Unlike the mean over the runs that got there, it does not drop the slowest trials; a
    run that did not get there within the trial only adds ``limit`` (a lower bound on its
    time), so of two conditions the one with more such runs is, if anything, favoured.
    """
    x = censored(runs, metric, limit)
    return float(x.mean()) if x.size else None


def mean_std(x: np.ndarray) -> str:
    if x.size == 0:
        return "-"
    std = float(x.std(ddof=1)) if x.size > 1 else 0.0
    return f"{x.mean():.2f} +- {std:.2f}"


def mann_whitney(a: np.ndarray, b: np.ndarray) -> float | None:
    from scipy import stats

    if a.size == 0 or b.size == 0:
        return None
    if np.ptp(np.concatenate([a, b])) == 0.0:
        return 1.0
    return float(stats.mannwhitneyu(a, b, alternative="two-sided").pvalue)


def fisher(ka: int, na: int, kb: int, nb: int) -> float:
    from scipy import stats

    return float(stats.fisher_exact([[ka, na - ka], [kb, nb - kb]])[1])


def p_text(p: float | None) -> str:
    return "-" if p is None else (f"{p:.1e}" if p < 1e-3 else f"{p:.3f}")
