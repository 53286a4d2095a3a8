"""The sweep report: ``report.md``, ``summary.csv``, ``tests.csv`` and PNG plots.

:func:`analyse` reads one sweep directory (or two, to compare them) into a
:class:`SweepReport`; :func:`write_report` writes it out. Runs are grouped by the override
keys whose value varies across runs (seeds are replicates, pooled within a group); the
tests compare the values of one *contrast* key (``condition`` when there is one, the sweep
label when comparing two sweeps, else the first varying key) within each combination of
the other keys. It works on partial sweeps: everything comes from the run directories
found, and the header says how many of the expected trials they are.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .plots import box_plot, rate_plot
from .preset import Reference, ReportPreset, find_preset
from .runs import Run, expected_trials, find_runs, group_keys
from .stats import (
    GroupKey,
    GroupTest,
    MetricSummary,
    contrast_tests,
    group_runs,
    metric_kinds,
    summarize,
)

SWEEP_KEY = "sweep"  # the group key that tells two compared sweeps apart


@dataclass
class SweepSource:
    """One sweep directory of a report and what was found in it."""

    label: str
    path: Path
    n_runs: int = 0
    expected: int | None = None


@dataclass
class SweepReport:
    """Everything a report shows, computed from the runs."""

    title: str
    sources: list[SweepSource]
    runs: list[Run]
    keys: list[str]
    fixed: dict[str, str]
    contrast: str | None
    kinds: dict[str, str]
    groups: dict[GroupKey, list[Run]]
    summaries: dict[GroupKey, dict[str, MetricSummary]]
    tests: list[GroupTest]
    reference: Reference | None = None
    notes: list[str] = field(default_factory=list)

    def count(self, status: str, runs: list[Run] | None = None) -> int:
        return sum(r.status == status for r in (self.runs if runs is None else runs))


def task_name(runs: list[Run]) -> str | None:
    """``task.name`` of the first run that records it in ``.hydra/config.yaml``."""
    for run in runs:
        try:
            cfg = yaml.safe_load((run.path / ".hydra" / "config.yaml").read_text())
            name = cfg.get("task", {}).get("name")
        except (OSError, yaml.YAMLError, AttributeError):
            continue
        if isinstance(name, str):
            return name
    return None


def _choose_contrast(keys: list[str], explicit: str | None, comparing: bool) -> str | None:
    if explicit:
        return explicit if explicit in keys else None
    if comparing:
        return SWEEP_KEY
    if "condition" in keys:
        return "condition"
    return keys[0] if keys else None


def analyse(sweep_dirs: list[str | Path], labels: list[str] | None = None,
            metrics: list[str] | None = None, contrast: str | None = None,
            preset: ReportPreset | None = None, reference: Reference | None = None,
            group_by: list[str] | None = None) -> SweepReport:
    """Read sweep directories and compute the report's groups, summaries and tests.

    Parameters
    ----------
    sweep_dirs : list of path
        One sweep directory, or two to compare side by side.
    labels : list of str, optional
        Names of the sweeps when comparing (default: directory names, made unique).
    metrics : list of str, optional
        Metrics to report (default: the preset's, else every numeric and bool metric).
    contrast : str, optional
        Override key the tests compare across.
    preset : ReportPreset, optional
        Default: the preset named like the runs' task, if any (:func:`find_preset`).
    reference : Reference, optional
        Reference values; default: the preset's.
    group_by : list of str, optional
        Group by these keys only, pooling the runs over the other varying keys
        (default: every varying key).
    """
    dirs = [Path(d) for d in sweep_dirs]
    comparing = len(dirs) > 1
    if labels is None:
        labels = [d.name or str(d) for d in dirs]
        if len(set(labels)) < len(labels):
            labels = [f"{i + 1}:{name}" for i, name in enumerate(labels)]
    if len(labels) != len(dirs):
        raise ValueError(f"got {len(labels)} labels for {len(dirs)} sweep directories")
    sources, runs = [], []
    for label, path in zip(labels, dirs):
        found = find_runs(path)
        if comparing:
            for run in found:
                run.sweep = label
                run.overrides = {SWEEP_KEY: label, **run.overrides}
        sources.append(SweepSource(label, path, len(found), expected_trials(path)))
        runs.extend(found)
    if not runs:
        raise FileNotFoundError(f"no runs (directories with .hydra/overrides.yaml) under "
                                f"{', '.join(map(str, dirs))}")
    notes = []
    if preset is None:
        name = task_name(runs)
        preset = find_preset(name) if name else None
        if preset is not None:
            notes.append(f"report preset: {name}")
    preset = preset or ReportPreset()
    keys, fixed = group_keys(runs)
    if group_by is not None:
        unknown = [k for k in group_by if k not in keys and k != SWEEP_KEY]
        if unknown:
            raise ValueError(f"group-by keys {', '.join(unknown)} do not vary across the runs; "
                             f"varying keys: {', '.join(keys) or 'none'}")
        pooled = [k for k in keys if k not in group_by and k != SWEEP_KEY]
        keys = ([SWEEP_KEY] if comparing else []) + [k for k in group_by if k != SWEEP_KEY]
        if pooled:
            notes.append(f"pooled over: {', '.join(pooled)}")
    chosen = _choose_contrast(keys, contrast or (None if comparing else preset.contrast),
                              comparing)
    if contrast and chosen is None:
        notes.append(f"contrast key '{contrast}' does not vary across the runs "
                     f"(varying keys: {', '.join(keys) or 'none'}): no tests")
    wanted = metrics or preset.metrics
    kinds = metric_kinds(runs, wanted)
    if wanted:
        missing = [m for m in wanted if m not in kinds]
        if missing:
            notes.append(f"metrics without numeric or bool values: {', '.join(missing)}")
    groups = group_runs(runs, keys)
    summaries = {g: {m: summarize(rs, m, k) for m, k in kinds.items()} for g, rs in groups.items()}
    tests = contrast_tests(groups, keys, chosen, kinds) if chosen else []
    return SweepReport(preset.title or "Sweep report", sources, runs, keys, fixed, chosen, kinds,
                       groups, summaries, tests, reference or preset.reference, notes)


# --- writing -------------------------------------------------------------------------------
def _fmt(x: float | None) -> str:
    return "" if x is None else f"{x:.4g}"


def _cell(s: MetricSummary) -> str:
    if s.n == 0:
        return "–"
    if s.kind == "bool":
        return f"{s.rate:.2f} ({s.successes}/{s.n})"
    std = f" ± {s.std:.3g}" if s.std is not None else ""
    return f"{s.mean:.4g}{std} (median {s.median:.4g}, n={s.n})"


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    def esc(text: str) -> str:
        return str(text).replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(esc(h) for h in header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(esc(c) for c in row) + " |" for row in rows]
    return lines + [""]


def _pivot(rep: SweepReport, metric: str) -> list[str]:
    """Rows: combinations of the non-contrast keys; columns: the contrast's values."""
    keys, contrast = rep.keys, rep.contrast
    ci = keys.index(contrast) if contrast in keys else None
    others = [k for k in keys if k != contrast]
    cols: list[str] = []
    rows: dict[GroupKey, dict[str, GroupKey]] = {}
    for g in rep.groups:
        if ci is None:  # no contrast: one column, a row per group
            col, rest = ("value" if keys else "all runs"), g
        else:
            col, rest = g[ci], g[:ci] + g[ci + 1:]
        if col not in cols:
            cols.append(col)
        rows.setdefault(rest, {})[col] = g
    refs = rep.reference
    has_ref = refs is not None and any(
        refs.lookup(dict(zip(keys, g)), metric) is not None for g in rep.groups)
    pair = [t for t in rep.tests if t.metric == metric] if len(cols) == 2 else []
    header = [*(others if ci is not None else keys),
              *(f"{contrast}={c}" if ci is not None else c for c in cols)]
    if has_ref:
        header += [f"{refs.label}: {c}" for c in cols]
    if pair:
        header += [f"p ({cols[0]} vs {cols[1]})"]
    lines_rows = []
    for rest, by_col in rows.items():
        row = [*rest]
        row += [_cell(rep.summaries[by_col[c]][metric]) if c in by_col else "" for c in cols]
        if has_ref:
            row += [_fmt(refs.lookup(dict(zip(keys, by_col[c])), metric)) if c in by_col else ""
                    for c in cols]
        if pair:
            stratum = dict(zip(others, rest))
            p = [t for t in pair if t.stratum == stratum]
            row.append((_fmt(p[0].p) if p[0].p is not None else "no variance") if p else "")
        lines_rows.append(row)
    return _table(header, lines_rows)


def _markdown(rep: SweepReport, plots: dict[str, str]) -> str:
    out = [f"# {rep.title}", ""]
    for src in rep.sources:
        runs = [r for r in rep.runs if not r.sweep or r.sweep == src.label]
        if src.expected is None:
            of = ""
        elif src.expected >= src.n_runs:
            of = f" of {src.expected} expected"
        else:  # the directory holds runs of several launches
            of = f" (its latest launch, multirun.yaml, had {src.expected} trials)"
        out.append(f"- sweep `{src.path}`" + (f" (**{src.label}**)" if len(rep.sources) > 1
                                              else "")
                   + f": found {src.n_runs} runs{of}: {rep.count('completed', runs)} completed, "
                   f"{rep.count('failed', runs)} failed, {rep.count('incomplete', runs)} "
                   "incomplete (killed or still running)")
    fixed = ", ".join(f"{k}={v}" for k, v in rep.fixed.items())
    out.append(f"- grouped by: {', '.join(f'`{k}`' for k in rep.keys) or 'nothing (one group)'}"
               + (f"; fixed: {fixed}" if fixed else "") + "; seeds pooled within a group")
    if rep.contrast:
        out.append(f"- tests between values of `{rep.contrast}` within each group of the other "
                   f"keys: Mann-Whitney U (two-sided) for numbers, Fisher's exact test for "
                   f"booleans; {len(rep.tests)} tests, Holm-adjusted p in the Tests section")
        untested = sum(t.p is None for t in rep.tests)
        if untested:
            out.append(f"- {untested} of them without a p-value: a group whose runs all have "
                       "the same value (no variance: identical runs) is no sample of "
                       "independent trials")
    out += [f"- {note}" for note in rep.notes] + ["", "## Runs per group", ""]
    rows = [[*g, str(len(rs)), str(rep.count("completed", rs)), str(rep.count("failed", rs)),
             str(rep.count("incomplete", rs))] for g, rs in rep.groups.items()]
    out += _table([*rep.keys, "runs", "completed", "failed", "incomplete"] if rep.keys
                  else ["runs", "completed", "failed", "incomplete"],
                  [r if rep.keys else r[-4:] for r in rows])
    for metric, kind in rep.kinds.items():
        what = "success rate (true/n)" if kind == "bool" else "mean ± std (median, n)"
        out += [f"## {metric}", "", f"{what}; null values left out", ""] + _pivot(rep, metric)
        if metric in plots:
            out += [f"![{metric}]({plots[metric]})", ""]
    if "__rates__" in plots:
        out += ["## Success rates", "", f"![success rates]({plots['__rates__']})", ""]
    if rep.tests:
        out += ["## Tests", ""] + _table(
            ["metric", "within", "a", "b", "test", "statistic", "n_a", "n_b", "p", "p (Holm)",
             "note"],
            [[t.metric, ", ".join(f"{k}={v}" for k, v in t.stratum.items()) or "all", t.a, t.b,
              t.test, _fmt(t.statistic), str(t.n_a), str(t.n_b), _fmt(t.p), _fmt(t.p_holm),
              t.note] for t in rep.tests])
    failed = [r for r in rep.runs if r.status == "failed"]
    out += [f"## Failed trials ({len(failed)})", ""]
    out += _table(["run", "overrides", "error"],
                  [[str(r.path), r.override_list, (r.error or "")[:300]] for r in failed]) \
        if failed else ["none", ""]
    incomplete = [r for r in rep.runs if r.status == "incomplete"]
    if incomplete:
        out += [f"## Incomplete trials ({len(incomplete)})", ""]
        out += _table(["run", "overrides"], [[str(r.path), r.override_list] for r in incomplete])
    return "\n".join(out)


def _write_csv(rep: SweepReport, path: Path) -> None:
    fields = ["metric", "kind", "n", "n_missing", "mean", "std", "median", "min", "max",
              "successes", "rate"]
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow([*rep.keys, "runs", "completed", "failed", "incomplete", *fields,
                    "reference"])
        for g, rs in rep.groups.items():
            counts = [len(rs), *(rep.count(s, rs) for s in ("completed", "failed", "incomplete"))]
            for metric, s in rep.summaries[g].items():
                ref = rep.reference.lookup(dict(zip(rep.keys, g)), metric) \
                    if rep.reference else None
                w.writerow([*g, *counts, *("" if (v := getattr(s, k)) is None else v
                                           for k in fields), "" if ref is None else ref])


def _write_tests(rep: SweepReport, path: Path) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["metric", "within", "contrast", "a", "b", "test", "statistic", "n_a", "n_b",
                    "p", "p_holm", "note"])
        for t in rep.tests:
            w.writerow([t.metric, ";".join(f"{k}={v}" for k, v in t.stratum.items()),
                        rep.contrast, t.a, t.b, t.test, "" if t.statistic is None else t.statistic,
                        t.n_a, t.n_b, "" if t.p is None else t.p,
                        "" if t.p_holm is None else t.p_holm, t.note])


def write_report(rep: SweepReport, out_dir: str | Path, plots: bool = True) -> list[Path]:
    """Write ``report.md``, ``summary.csv``, ``tests.csv`` and (optionally) PNG plots."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    figures: dict[str, str] = {}
    if plots:
        for metric, kind in rep.kinds.items():
            if kind == "numeric":
                path = box_plot(rep.groups, rep.keys, metric, out / f"box_{_safe(metric)}.png",
                                rep.contrast, rep.reference)
                figures[metric] = path.name
                written.append(path)
        rates = [m for m, k in rep.kinds.items() if k == "bool"]
        if rates:
            path = rate_plot(rep.groups, rep.keys, rates, out / "success_rates.png")
            figures["__rates__"] = path.name
            written.append(path)
    (out / "report.md").write_text(_markdown(rep, figures) + "\n")
    _write_csv(rep, out / "summary.csv")
    _write_tests(rep, out / "tests.csv")
    return [out / "report.md", out / "summary.csv", out / "tests.csv", *written]


__all__ = ["SweepReport", "SweepSource", "analyse", "task_name", "write_report"]
