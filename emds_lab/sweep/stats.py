"""Statistics of a sweep: per-group summaries of every metric and tests between groups.

Metrics are taken generically from the completed runs' ``metrics.json``: a metric whose
values are all numbers is *numeric* (mean, standard deviation with ddof=1, median, min,
max); one whose values are all booleans is *bool* (success rate = true / n). ``null``
values (e.g. a time that was never reached) are left out and counted as missing.

Tests compare the groups that differ only in the *contrast* key (e.g. ``condition``):
two-sided Mann-Whitney U for numeric metrics, Fisher's exact test for bool metrics, with
Holm's step-down adjustment over all tests of a report. A rank test needs spread within
each group: a group of several runs that all have the same value of a numeric metric
(identical runs, e.g. a deterministic task whose seed changes nothing) is no sample of
independent trials, so such a comparison is listed with the reason and no p-value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import combinations
from typing import Any

import numpy as np
from scipy import stats

from .runs import UNSET, Run

GroupKey = tuple[str, ...]


@dataclass(frozen=True)
class MetricSummary:
    """One metric over one group's completed runs."""

    metric: str
    kind: str  # "numeric" | "bool"
    n: int  # runs with a value
    n_missing: int  # completed runs where the metric is null or absent
    mean: float | None = None
    std: float | None = None
    median: float | None = None
    min: float | None = None
    max: float | None = None
    successes: int | None = None
    rate: float | None = None


@dataclass(frozen=True)
class GroupTest:
    """A test of one metric between two values of the contrast key, within one stratum."""

    metric: str
    stratum: dict[str, str]  # the other group keys, fixed
    a: str
    b: str
    test: str  # "mann-whitney-u" | "fisher-exact"
    statistic: float | None
    p: float | None  # None: not tested (see ``note``)
    n_a: int
    n_b: int
    p_holm: float | None = math.nan
    note: str = ""  # why there is no p-value, e.g. a group without variance


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def metric_kinds(runs: list[Run], only: list[str] | None = None) -> dict[str, str]:
    """``{metric: "numeric" | "bool"}`` for the metrics of the completed runs, in first-seen
    order. Metrics with other values (strings, lists, a mix) are left out."""
    names: dict[str, None] = {}
    for run in runs:
        if run.status == "completed":
            names.update(dict.fromkeys(run.metrics))
    kinds: dict[str, str] = {}
    for name in (only if only is not None else names):
        values = [r.metrics.get(name) for r in runs if r.status == "completed"]
        values = [v for v in values if v is not None]
        if values and all(isinstance(v, bool) for v in values):
            kinds[name] = "bool"
        elif values and all(_is_number(v) for v in values):
            kinds[name] = "numeric"
    return kinds


def metric_values(runs: list[Run], metric: str) -> np.ndarray:
    """The non-null values of ``metric`` over the completed runs, shape (n,)."""
    values = [r.metrics.get(metric) for r in runs if r.status == "completed"]
    return np.array([float(v) for v in values if v is not None], dtype=float)


def summarize(runs: list[Run], metric: str, kind: str) -> MetricSummary:
    """Summary of one metric over ``runs`` (see the module docstring)."""
    x = metric_values(runs, metric)
    n_completed = sum(r.status == "completed" for r in runs)
    n, missing = x.size, n_completed - x.size
    if n == 0:
        return MetricSummary(metric, kind, 0, missing)
    if kind == "bool":
        k = int(x.sum())
        return MetricSummary(metric, kind, n, missing, successes=k, rate=k / n)
    return MetricSummary(metric, kind, n, missing, mean=float(x.mean()),
                         std=float(x.std(ddof=1)) if n > 1 else None,
                         median=float(np.median(x)), min=float(x.min()), max=float(x.max()))


def group_runs(runs: list[Run], keys: list[str]) -> dict[GroupKey, list[Run]]:
    """Runs by their values of ``keys`` (a key a run does not override counts as
    :data:`~emds_lab.sweep.runs.UNSET`), in first-seen order."""
    groups: dict[GroupKey, list[Run]] = {}
    for run in runs:
        groups.setdefault(tuple(run.overrides.get(k, UNSET) for k in keys), []).append(run)
    return groups


def no_variance(x: np.ndarray) -> bool:
    """True for several values that are all equal (identical runs), shape (n,)."""
    return x.size > 1 and float(np.ptp(x)) == 0.0


def _untestable(xa: np.ndarray, xb: np.ndarray, a: str, b: str, kind: str) -> str:
    """Why two groups of a numeric metric cannot be rank-tested, or ``""``."""
    if kind != "numeric":
        return ""
    flat = [f"{name} ({x.size} runs, all {x[0]:.6g})" for name, x in ((a, xa), (b, xb))
            if no_variance(x)]
    if not flat:
        return ""
    return "no variance in " + " and ".join(flat) + ": identical runs, no p-value"


def _test(xa: np.ndarray, xb: np.ndarray, kind: str) -> tuple[str, float, float]:
    if kind == "bool":
        ka, kb = int(xa.sum()), int(xb.sum())
        table = [[ka, xa.size - ka], [kb, xb.size - kb]]
        odds, p = stats.fisher_exact(table)
        return "fisher-exact", float(odds), float(p)
    if np.ptp(np.concatenate([xa, xb])) == 0.0:  # all equal: no evidence of a difference
        return "mann-whitney-u", xa.size * xb.size / 2.0, 1.0
    res = stats.mannwhitneyu(xa, xb, alternative="two-sided")
    return "mann-whitney-u", float(res.statistic), float(res.pvalue)


def holm(p: list[float]) -> list[float]:
    """Holm's step-down adjusted p-values (same order as ``p``)."""
    m = len(p)
    order = sorted(range(m), key=lambda i: p[i])
    adjusted, running = [0.0] * m, 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        adjusted[i] = running
    return adjusted


def contrast_tests(groups: dict[GroupKey, list[Run]], keys: list[str], contrast: str,
                   kinds: dict[str, str]) -> list[GroupTest]:
    """Tests between every pair of ``contrast`` values, within each stratum of the other
    keys, for every metric in ``kinds``; Holm-adjusted over the returned list."""
    if contrast not in keys:
        return []
    ci = keys.index(contrast)
    strata: dict[GroupKey, dict[str, list[Run]]] = {}
    for gkey, runs in groups.items():
        rest = gkey[:ci] + gkey[ci + 1:]
        strata.setdefault(rest, {})[gkey[ci]] = runs
    others = [k for k in keys if k != contrast]
    tests: list[GroupTest] = []
    for rest, by_value in strata.items():
        for a, b in combinations(by_value, 2):
            for metric, kind in kinds.items():
                xa, xb = metric_values(by_value[a], metric), metric_values(by_value[b], metric)
                if xa.size == 0 or xb.size == 0:
                    continue
                stratum = dict(zip(others, rest))
                note = _untestable(xa, xb, str(a), str(b), kind)
                if note:
                    tests.append(GroupTest(metric, stratum, a, b, "mann-whitney-u", None, None,
                                           xa.size, xb.size, None, note))
                    continue
                name, statistic, p = _test(xa, xb, kind)
                tests.append(GroupTest(metric, stratum, a, b, name, statistic, p, xa.size,
                                       xb.size))
    tested = [t for t in tests if t.p is not None]
    adjusted = dict(zip(map(id, tested), holm([t.p for t in tested])))
    return [GroupTest(**{**t.__dict__, "p_holm": adjusted[id(t)]}) if t.p is not None else t
            for t in tests]


__all__ = ["GroupTest", "MetricSummary", "contrast_tests", "group_runs", "holm",
           "metric_kinds", "metric_values", "no_variance", "summarize"]
