"""The results page (``docs/results.md``): the paper's experiments as shipped evidence.

The ``section_*`` functions read the runs of a study sweep (:mod:`emds_lab.experiments.study`)
and write one Markdown section with its figures into ``docs/``; :func:`assemble` joins the
sections that exist into ``docs/results.md``. ``emds-lab-results``
(:mod:`emds_lab.cli.results`) runs the sweeps and does both.

Exp. 1 statistics, per object and condition: trials whose prior mean already lay within
the tolerance (``estimated_at_start``) are left out of the time columns and counted apart.
A time is reported two ways (:mod:`emds_lab.experiments.statistics`): averaged over the
trials that got there (n says how many), and as the restricted mean over all trials.
Success is ``grasped`` with Fisher's exact test. Per-trial rows go to
``docs/results/exp1_<estimate>_trials.csv`` (:func:`write_trials_csv`).
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from emds_lab.sweep.runs import Run

from .registry import DEVELOPMENT, FIRST_HELD_OUT_SEED
from .statistics import (
    TRIAL_DURATION,
    censored,
    fisher,
    mann_whitney,
    mean_std,
    metric_values,
    p_text,
)
from .study import Seeds, completed_runs, numerics_of

#: The paper's Exp. 1 numbers (section IV-C, pooled over the objects): mean, std (s).
PAPER_EXP1 = {("lmds", "time_to_estimate"): (14.7, 6.2), ("emds", "time_to_estimate"): (9.6, 5.6),
              ("lmds", "time_to_reach"): (15.7, 5.0), ("emds", "time_to_reach"): (11.0, 4.9)}
OBJECTS = ("cylinder", "cross", "drill")
SECTIONS = ("exp1_mode", "exp1_mean", "exp2a", "exp2b", "eq6", "fig1", "notes")


def _by(runs: list[Run], **match: str) -> list[Run]:
    return [r for r in runs if all(r.overrides.get(k) == v for k, v in match.items())]


def section_meta(name: str, title: str, command: str, seeds: Seeds | None, commit: str,
                 role: str, trials: int, **extra: Any) -> dict[str, Any]:
    """What a section records about itself in ``docs/results/<name>.json`` beside its
    Markdown: the page's intro (:func:`intro`) and the notes' templates read it."""
    return {"section": name, "title": title, "command": command,
            "seeds": None if seeds is None else str(seeds), "role": role, "commit": commit,
            "trials": trials, **extra}


def header(meta: dict[str, Any]) -> list[str]:
    """The Markdown lines that open a study's section, from its :func:`section_meta`."""
    numerics = meta.get("numerics")
    paths = f" Floating-point code paths: {numerics}." if numerics else ""
    return [f"## {meta['title']}", "", f"Command: `{meta['command']}`  ",
            f"Seeds {meta['seeds']} ({meta['role']}); {meta['trials']} completed trials; "
            f"produced from commit `{meta['commit']}`.{paths}", ""]


def write_section(docs: Path, meta: dict[str, Any], lines: list[str]) -> Path:
    """Write ``docs/results/<section>.md`` and its ``.json`` (``meta``); returns the first."""
    out = docs / "results" / f"{meta['section']}.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines))
    out.with_suffix(".json").write_text(json.dumps(meta, indent=1, default=float) + "\n")
    return out


# --- Experiment 1 ---------------------------------------------------------------------------
def exp1_table(runs: list[Run]) -> tuple[list[str], dict[str, Any]]:
    """Markdown rows of the Exp. 1 table and the numbers behind them (for tests, ratios)."""
    rows = ["| object | condition | n | flagged | time to estimate (s) | first crossing (s) "
            "| time to reach (s) | grasped | failures |",
            "|---|---|---|---|---|---|---|---|---|"]
    numbers: dict[str, Any] = {}
    for obj in OBJECTS:
        per: dict[str, dict[str, Any]] = {}
        for cond in ("lmds", "emds"):
            group = _by(runs, object=obj, condition=cond)
            if not group:
                continue
            flagged = [r for r in group if r.metrics.get("estimated_at_start")]
            kept = [r for r in group if not r.metrics.get("estimated_at_start")]
            fails: dict[str, int] = {}
            for r in group:
                if r.metrics.get("failure"):
                    fails[r.metrics["failure"]] = fails.get(r.metrics["failure"], 0) + 1
            est, first, reach = (metric_values(kept, m) for m in
                                 ("time_to_estimate", "time_to_estimate_first", "time_to_reach"))
            grasped = sum(bool(r.metrics.get("grasped")) for r in group)
            per[cond] = {"n": len(group), "kept": kept, "grasped": grasped,
                         "est": est, "reach": reach, "flagged": len(flagged)}
            rows.append(
                f"| {obj} | {cond.upper()} | {len(group)} | {len(flagged)} | {mean_std(est)} "
                f"(n {est.size}) | {mean_std(first)} (n {first.size}) | {mean_std(reach)} "
                f"(n {reach.size}) | {grasped}/{len(group)} | "
                f"{', '.join(f'{k} {v}' for k, v in sorted(fails.items())) or '-'} |")
        if len(per) == 2:
            e, lm = per["emds"], per["lmds"]
            res = {"success_emds": e["grasped"] / e["n"], "success_lmds": lm["grasped"] / lm["n"],
                   "p_grasped": fisher(e["grasped"], e["n"], lm["grasped"], lm["n"])}
            for metric, key in (("time_to_estimate", "est"), ("time_to_reach", "reach")):
                ratio = (float(e[key].mean() / lm[key].mean())
                         if e[key].size and lm[key].size else None)
                ce, cl = censored(e["kept"], metric), censored(lm["kept"], metric)
                res[f"ratio_{metric}"], res[f"p_{metric}"] = ratio, mann_whitney(ce, cl)
                # the restricted means (:func:`restricted_mean`) of the same capped times
                rm_e = float(ce.mean()) if ce.size else None
                rm_l = float(cl.mean()) if cl.size else None
                res[f"rmean_{metric}_emds"], res[f"rmean_{metric}_lmds"] = rm_e, rm_l
                res[f"rmean_ratio_{metric}"] = rm_e / rm_l if rm_e and rm_l else None
            numbers[obj] = res
    return rows, numbers


def exp1_tests_rows(numbers: dict[str, Any]) -> list[str]:
    rows = ["| object | EMDS/LMDS estimate | p (MW) | EMDS/LMDS reach | p (MW) "
            "| success EMDS / LMDS | p (Fisher) |", "|---|---|---|---|---|---|---|"]
    for obj, r in numbers.items():
        def ratio(key: str) -> str:
            return "-" if r[key] is None else f"{r[key]:.2f}"
        rows.append(f"| {obj} | {ratio('ratio_time_to_estimate')} | "
                    f"{p_text(r['p_time_to_estimate'])} | {ratio('ratio_time_to_reach')} | "
                    f"{p_text(r['p_time_to_reach'])} | "
                    f"{100 * r['success_emds']:.0f} % / {100 * r['success_lmds']:.0f} % | "
                    f"{p_text(r['p_grasped'])} |")
    return rows


def exp1_restricted_rows(numbers: dict[str, Any]) -> list[str]:
    """The restricted means (every trial; 30 s for one that did not get there)."""
    rows = ["| object | estimate EMDS / LMDS (s) | ratio | reach EMDS / LMDS (s) | ratio |",
            "|---|---|---|---|---|"]
    for obj, r in numbers.items():
        cells = []
        for metric in ("time_to_estimate", "time_to_reach"):
            e, lm = r[f"rmean_{metric}_emds"], r[f"rmean_{metric}_lmds"]
            q = r[f"rmean_ratio_{metric}"]
            cells += ["-" if e is None else f"{e:.2f} / {lm:.2f}", "-" if q is None else f"{q:.2f}"]
        rows.append(f"| {obj} | " + " | ".join(cells) + " |")
    return rows


#: Columns of ``docs/results/exp1_<estimate>_trials.csv`` after object, condition, seed.
TRIAL_COLUMNS = ("estimated_at_start", "time_to_estimate", "time_to_estimate_first",
                 "time_to_reach", "grasped", "failure", "duration", "n_contacts",
                 "n_filter_updates", "n_lifts", "final_estimate_error", "final_reach_distance")


def write_trials_csv(runs: list[Run], path: Path) -> Path:
    """One row per trial (object, condition, seed and :data:`TRIAL_COLUMNS`), sorted; an
    empty cell is a time never reached or a failure that did not happen."""
    import csv

    def key(r: Run) -> tuple:
        seed = r.overrides.get("seed", "")
        return (r.overrides.get("object", ""), r.overrides.get("condition", ""),
                int(seed) if seed.lstrip("-").isdigit() else 0)

    def cell(v: Any) -> Any:
        if v is None:
            return ""
        return round(v, 4) if isinstance(v, float) else v

    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(("object", "condition", "seed", *TRIAL_COLUMNS))
        for r in sorted(runs, key=key):
            w.writerow((*key(r), *(cell(r.metrics.get(c)) for c in TRIAL_COLUMNS)))
    return path


def exp1_box_plot(runs: list[Run], path: Path, title: str) -> Path:
    """Fig.-5-style box plots: time to estimate and to reach, LMDS vs EMDS, per object."""
    from matplotlib.figure import Figure  # no pyplot: no global backend or figure registry

    fig = Figure(figsize=(10, 4))
    axes = fig.subplots(1, 2, sharey=True)
    for ax, metric, label in zip(axes, ("time_to_estimate", "time_to_reach"),
                                 ("time to estimate (s)", "time to reach (s)")):
        data, ticks, colors = [], [], []
        for obj in OBJECTS:
            for cond, color in (("lmds", "tab:red"), ("emds", "tab:blue")):
                kept = [r for r in _by(runs, object=obj, condition=cond)
                        if not r.metrics.get("estimated_at_start")]
                data.append(metric_values(kept, metric))
                ticks.append(f"{obj}\n{cond.upper()}")
                colors.append(color)
        box = ax.boxplot(data, patch_artist=True)
        for patch, color in zip(box["boxes"], colors):
            patch.set_facecolor(color)
            patch.set_alpha(0.5)
        ax.set_xticks(range(1, len(ticks) + 1), ticks, fontsize=8)
        ax.set_title(label)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("s")
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    return path


def section_exp1(sweep_dir: Path | list[Path], docs: Path, seeds: Seeds, estimate: str,
                 command: str,
                 commit: str, role: str) -> tuple[Path, dict[str, Any]]:
    runs = completed_runs(sweep_dir)
    rows, numbers = exp1_table(runs)
    fig = exp1_box_plot(runs, docs / f"exp1_{estimate}_box.png",
                        f"Experiment 1 (attractor: particles' {estimate}), seeds {seeds}")
    ref = {k: f"{m} +- {sd} s" for k, (m, sd) in
           ((f"{c}_{t}", v) for (c, t), v in PAPER_EXP1.items())}
    paper = (f"Paper (pooled over objects, n = 50 per object and condition): estimate LMDS "
             f"{ref['lmds_time_to_estimate']}, EMDS {ref['emds_time_to_estimate']} (ratio "
             f"0.65); reach LMDS {ref['lmds_time_to_reach']}, EMDS {ref['emds_time_to_reach']}"
             " (ratio 0.70).")
    meta = section_meta(f"exp1_{estimate}", "Experiment 1: search and grasp by touch "
                        f"(attractor = particles' {estimate})", command, seeds, commit, role,
                        len(runs), numerics=numerics_of(runs), numbers=numbers)
    lines = header(meta)
    csv_path = write_trials_csv(runs, docs / "results" / f"exp1_{estimate}_trials.csv")
    restricted = ("Restricted means over every trial (not only those that got there; a trial "
                  f"that did not within {TRIAL_DURATION:.0f} s counts {TRIAL_DURATION:.0f} s), "
                  "the same flagged trials left out:")
    lines += rows + ["", *exp1_tests_rows(numbers), "", restricted, "",
                     *exp1_restricted_rows(numbers), "", paper, "",
                     f"Every trial's metrics: [`{csv_path.name}`](results/{csv_path.name}).", "",
                     f"![Experiment 1 box plots]({fig.name})", ""]
    return write_section(docs, meta, lines), numbers


# --- Experiment 2 ---------------------------------------------------------------------------
EXP2_METRICS = (("reached", "reached"), ("time_to_reach", "time to reach (s)"),
                ("n_collisions", "collisions"), ("displacement", "obstacle displacement (m)"),
                ("max_force", "largest force (N)"), ("max_lateral_deviation",
                                                     "largest lateral deviation (m)"),
                ("max_altitude_gain", "largest climb (m)"))


def exp2_rows(runs: list[Run], conditions: tuple[str, ...], baseline: str) -> list[str]:
    metrics = [(m, label) for m, label in EXP2_METRICS if any(m in r.metrics for r in runs)]
    rows = ["| condition | n | " + " | ".join(label for _, label in metrics) + " |",
            "|---|---|" + "---|" * len(metrics)]
    base = _by(runs, condition=baseline)
    for cond in conditions:
        group = _by(runs, condition=cond)
        if not group:
            continue
        cells = []
        for m, _ in metrics:
            if m == "reached":
                k = sum(bool(r.metrics.get(m)) for r in group)
                kb = sum(bool(r.metrics.get(m)) for r in base)
                p = ("" if cond == baseline
                     else f" (p {p_text(fisher(k, len(group), kb, len(base)))})")
                cells.append(f"{k}/{len(group)}{p}")
            else:
                x = metric_values(group, m)
                p = ("" if cond == baseline
                     else f" (p {p_text(mann_whitney(x, metric_values(base, m)))})")
                cells.append(f"{mean_std(x)}{p}")
        rows.append(f"| {cond} | {len(group)} | " + " | ".join(cells) + " |")
    return rows


def section_exp2(name: str, sweep_dir: Path | list[Path], docs: Path, seeds: Seeds, command: str,
                 commit: str, role: str) -> Path:
    runs = completed_runs(sweep_dir)
    if name == "exp2a":
        title = "Experiment 2a: reaching over obstacles (s = time since contact)"
        rows = exp2_rows(runs, ("emds", "exp2a_demo", "ignore"), "ignore")
        paper = ("Paper: no numbers (Figs. 10-12 show single runs: with the learned h_s the "
                 "hand climbs over the obstacles after each collision). Tolerance to the "
                 "target here: 2 cm (this project's; the paper gives none). p: against "
                 "`ignore`.")
    else:
        title = "Experiment 2b: navigating between obstacles (s = time since contact, angle)"
        rows = exp2_rows(runs, ("emds", "ignore"), "ignore")
        paper = ("Paper: no numbers (Fig. 16: with h_s the robot detours round the obstacles "
                 "by the contact angle; with h = 0.5 it pushes them). p: against `ignore`.")
    meta = section_meta(name, title, command, seeds, commit, role, len(runs),
                        numerics=numerics_of(runs))
    return write_section(docs, meta, header(meta) + rows + ["", paper, ""])


def section_fig1(docs: Path, command: str, commit: str, root: Path) -> Path:
    """Run the four Fig. 1 tasks and copy their figures into ``docs/``."""
    import shutil

    title = "Fig. 1: EMDS in 2-D (kinematic)"
    tasks = ("fig1a", "fig1b", "fig1c", "fig1d")
    lines = [f"## {title}", "", f"Command: `{command}`  ",
             f"Produced from commit `{commit}`. The paper's Fig. 1 (a)-(d): same settings "
             "(A = 10 I, phi_c = 81 deg; (c) phi_c = 90 deg; (d) the rotating A, 160 deg, "
             "speed x3).",
             ""]
    for name in tasks:
        run_dir = root / name
        code = subprocess.run([sys.executable, "-m", "emds_lab.cli", f"task={name}",
                               f"hydra.run.dir={run_dir}"], capture_output=True,
                              text=True, check=False).returncode
        pngs = sorted(run_dir.glob("*.png"))
        if code != 0 or not pngs:
            raise RuntimeError(f"task={name} failed (exit {code}); see {run_dir}")
        for png in pngs:
            target = docs / f"{name}_{png.name}" if not png.name.startswith(name) \
                else docs / png.name
            shutil.copyfile(png, target)
            lines.append(f"![{name}]({target.name})")
        lines.append("")
    meta = section_meta("fig1", title, command, None, commit, DEVELOPMENT, len(tasks))
    return write_section(docs, meta, lines)


def intro(docs: Path) -> str:
    """The page's opening, from what each section recorded (:func:`section_meta`)."""
    rows = ["| section | seeds | role | trials | commit |", "|---|---|---|---|---|"]
    for name in SECTIONS:
        path = docs / "results" / f"{name}.json"
        if not path.is_file():
            continue
        m = json.loads(path.read_text())
        r = None if m["seeds"] is None else Seeds.parse(m["seeds"])
        seeds = "-" if r is None else f"{r.start}-{r.stop - 1}"
        rows.append(f"| {m['title']} | {seeds} | {m['role']} | {m['trials']} | "
                    f"`{m['commit']}` |")
    return "\n".join([
        "# Results", "", *textwrap.wrap(
        "The paper's experiments run in this repository's simulation, regenerated by "
        "`emds-lab-results` (README, \"Results\"); the metrics are defined in the README "
        "(Experiment 1). Each section names the command, the seeds and the commit its trials "
        "ran on:", width=92, break_on_hyphens=False), "", *rows, "", *textwrap.wrap(
        f"Seeds below {FIRST_HELD_OUT_SEED} are for development. A range is held out only when "
        "each of its seeds was run once, on the commit its section names: "
        "`docs/results/registry.json` lists every seed range a shipped figure reported and "
        "each code state it ran on.", width=92, break_on_hyphens=False), ""])


def page(docs: Path) -> str:
    """``docs/results.md``: the intro, then the sections present under ``docs/results/``
    (``notes.md`` is rendered from ``docs/templates/notes.md``, :mod:`.pages`)."""
    parts = [intro(docs).rstrip(), ""]
    for name in SECTIONS:
        path = docs / "results" / f"{name}.md"
        if path.is_file():
            parts += [path.read_text().rstrip(), ""]
    return "\n".join(parts) + "\n"


def assemble(docs: Path) -> Path:
    """Write :func:`page` to ``docs/results.md``."""
    out = docs / "results.md"
    out.write_text(page(docs))
    return out


def section_eq6(docs: Path, command: str, commit: str, seeds: Seeds) -> Path:
    """Eq. 6 on kinesthetic-style demonstrations (Exp. 2b field), one per seed."""
    from hydra import compose, initialize_config_dir

    from emds_lab.experiments.exp2.kinesthetic import detour_heading, eq6_on_demonstration
    from emds_lab.paths import CONF_DIR
    from emds_lab.tasks.base import build_component, build_ds

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["task=navigate_angle", "plant.world.objects=[]",
                                           "log.enabled=false"])
    ds, plant = build_ds(cfg), build_component(cfg, "plant", rng=np.random.default_rng(0))
    rows = ["| seed | detour heading (rad) | points | usable | median error | mean error "
            "| 90 % error | skipped |", "|---|---|---|---|---|---|---|---|"]
    try:
        for seed in range(seeds.start, seeds.stop):
            rng = np.random.default_rng(seed)
            heading = detour_heading(rng)
            r = eq6_on_demonstration(plant, ds, np.array(cfg.task.x0), np.array(cfg.task.target),
                                     np.array(cfg.od.region.center),
                                     float(cfg.od.region.inner_radius),
                                     np.deg2rad(cfg.od.alpha_deg), heading, rng)
            skipped = ", ".join(f"{k[8:]} {v}" for k, v in r.items()
                                if k.startswith("skipped_") and v) or "-"
            rows.append(f"| {seed} | {heading:+.2f} | {r['n_points']} | "
                        f"{100 * r['usable_fraction']:.0f} % | {r['median_error']:.3f} | "
                        f"{r['mean_error']:.3f} | {r['p90_error']:.3f} | {skipped} |")
    finally:
        plant.close()
    title = "Eq. 6 on kinesthetic-style demonstrations"
    lines = [f"## {title}", "", f"Command: `{command}`  ",
             f"Seeds {seeds}; produced from commit `{commit}`. A scripted person guides the "
             "PyBullet arm along a detour path (minimum-jerk segments at jittered speeds, "
             "tremor, drift correction; `emds_lab.experiments.exp2.kinesthetic`), not the "
             "EMDS; eq. 6 recovers h from the measured velocity inside the Exp. 2b region and "
             "is scored against the h the planned heading means. `unexplained`: no h brings "
             "G_x(h) within half the measured speed (the person's speed differs from the "
             "field's, e.g. at the stops between segments).", "", *rows, ""]
    meta = section_meta("eq6", title, command, seeds, commit, DEVELOPMENT,
                        seeds.stop - seeds.start)
    return write_section(docs, meta, lines)
