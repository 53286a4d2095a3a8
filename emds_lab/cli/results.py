"""``emds-lab-results``: run a study and write its section of ``docs/results.md``.

::

    emds-lab-results exp1 --seeds 6000:6050            # both attractors (mode, mean)
    emds-lab-results exp1 --seeds 0:10 --estimate mode  # a development sweep
    emds-lab-results exp2a --seeds 6000:6050
    emds-lab-results exp2b --seeds 6000:6050
    emds-lab-results eq6 --seeds 0:8                   # eq. 6 on kinesthetic demonstrations
    emds-lab-results fig1
    emds-lab-results all --seeds 6000:6050
    emds-lab-results pages                             # only rewrite the pages (no runs)

The sweeps go to ``runs/results/<study>_<start>_<stop>``; sweeps already there inside the
range are reused and only the seeds none covers are run (and a rerun resumes an
interrupted sweep, skipping its completed trials); the section
(``docs/results/<study>.md``), its figures
(``docs/*.png``) and the assembled ``docs/results.md`` are rewritten from them. Each
section records its command, seeds, role, commit and counts in ``docs/results/<study>.json``
and its runs in the seed-range registry (:mod:`emds_lab.experiments.registry`), which
decides the role a range is printed with. ``pages`` renders every page of
``docs/templates/`` (:func:`emds_lab.experiments.pages.render_all`) and reassembles
``docs/results.md``.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from emds_lab.args import ArgumentParser
from emds_lab.experiments import pages as P
from emds_lab.experiments import registry as REG
from emds_lab.experiments import results as R
from emds_lab.experiments import study as S

STUDIES = ("exp1", "exp2a", "exp2b", "eq6", "fig1", "all", "pages")


def _parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="emds-lab-results", description=__doc__.splitlines()[0])
    p.add_argument("study", choices=STUDIES)
    p.add_argument("--seeds", default="1000:1050", help="seed range START:STOP (half-open)")
    p.add_argument("--estimate", default="mode,mean",
                   help="Exp. 1 attractors to study: mode, mean or both (default)")
    p.add_argument("--role", default=None,
                   help="what the seed range is, printed on the page (default: held out when "
                        "the range starts at 1000 or above and the registry reports it from no "
                        "other commit, else development)")
    p.add_argument("--jobs", type=int, default=2, help="parallel trials (default 2)")
    p.add_argument("--runs", type=Path, default=Path("runs/results"),
                   help="where the sweeps go (default runs/results)")
    p.add_argument("--docs", type=Path, default=Path("docs"), help="output (default docs)")
    p.add_argument("--no-run", action="store_true",
                   help="only rewrite the page from the sweeps already there (eq6 and fig1 "
                        "keep their sections)")
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        return _main(argv)
    except KeyboardInterrupt:  # Ctrl-C: the sweep's workers stop with it, its record stays
        print("emds-lab-results: interrupted; the same command resumes (completed trials are "
              "kept)", file=sys.stderr)
        return 130


def _main(argv: list[str] | None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        seeds = S.Seeds.parse(args.seeds)
        estimates = [e.strip() for e in args.estimate.split(",") if e.strip()]
        bad = [e for e in estimates if e not in ("mode", "mean")]
        if bad or not estimates:
            raise ValueError(f"--estimate {args.estimate!r}: expected mode, mean or both")
        if args.jobs < 1:
            raise ValueError(f"--jobs {args.jobs}: expected >= 1")
    except ValueError as err:
        print(f"emds-lab-results: {err}", file=sys.stderr)
        return 2
    docs, runs_root = args.docs, args.runs
    if args.study == "pages":
        return _pages(docs)
    commit = S.git_commit(Path.cwd())
    docs.mkdir(parents=True, exist_ok=True)
    registry_path = docs / REG.REGISTRY
    try:
        registry = REG.load(registry_path)
    except REG.RegistryError as err:
        print(f"emds-lab-results: {err}", file=sys.stderr)
        return 2
    studies = ("exp1", "exp2a", "exp2b", "eq6", "fig1") if args.study == "all" else (args.study,)
    failed = 0
    for study in studies:
        if args.no_run and study in ("eq6", "fig1"):
            continue  # nothing to reread: their sections stay as they are
        if study == "eq6":
            eq6_seeds = seeds if args.study == "eq6" else S.Seeds(0, 8)
            out = R.section_eq6(docs, f"emds-lab-results eq6 --seeds {eq6_seeds}", commit,
                                eq6_seeds)
            REG.record(registry_path, "eq6", eq6_seeds, commit,
                       [f"{docs.name}/results.md", f"{docs.name}/results/{out.name}"])
            continue
        if study == "fig1":
            R.section_fig1(docs, "emds-lab-results fig1", commit, runs_root / "fig1")
            continue
        variants = ([(f"exp1_{e}", ["experiment=exp1", f"task.estimate={e}"], e)
                     for e in estimates] if study == "exp1" else
                    [(study, [f"experiment={study}"], None)])
        for prefix, overrides, estimate in variants:
            if not args.no_run:
                kept, missing = S.chunks(runs_root, prefix, seeds)
                todo = [(d, S.Seeds(*map(int, d.name.rsplit("_", 2)[1:])))
                        for d in kept if not S.sweep_finished(d)]
                todo += [(runs_root / f"{prefix}_{m.start}_{m.stop}", m) for m in missing]
                for sweep, part in todo:
                    if not (sweep / "COMMIT").is_file():
                        S.record_commit(sweep, commit)
                    failed |= S.run_study([*overrides, f"seed={part.hydra}"], sweep,
                                          args.jobs) != 0
            dirs = S.chunks(runs_root, prefix, seeds)[0]
            if not dirs:
                print(f"emds-lab-results: no sweep of {prefix} for seeds {seeds} under "
                      f"{runs_root} (run without --no-run)", file=sys.stderr)
                return 2
            recorded = [(d, S.recorded_commit(d, commit)) for d in dirs]
            commits = sorted({c for _, c in recorded})
            role = args.role or REG.role(registry, prefix, seeds, commits)
            try:
                if estimate is not None:
                    command = f"emds-lab-results exp1 --seeds {seeds} --estimate {estimate}"
                    out, _ = R.section_exp1(dirs, docs, seeds, estimate, command,
                                            ", ".join(commits), role)
                else:
                    out = R.section_exp2(study, dirs, docs, seeds, f"emds-lab-results {study} "
                                         f"--seeds {seeds}", ", ".join(commits), role)
            except ValueError as err:  # a run's metrics.json that is not the task's numbers
                print(f"emds-lab-results: {err}", file=sys.stderr)
                return 2
            files = [f"{docs.name}/results.md", f"{docs.name}/results/{out.name}"]
            for d, code in recorded:
                REG.record(registry_path, prefix, S.Seeds(*map(int, d.name.rsplit("_", 2)[1:])),
                           code, files)
            print(f"emds-lab-results: {out}")
    page = R.assemble(docs)
    print(f"emds-lab-results: {page}")
    return 1 if failed else 0


def _pages(docs: Path) -> int:
    """Render every template under the repository that holds ``docs`` and reassemble the
    results page; one line per page rewritten."""
    try:
        changed = P.render_all(docs.resolve().parent)
    except P.PageError as err:
        print(f"emds-lab-results: {err}", file=sys.stderr)
        return 2
    page = R.assemble(docs)
    for path in [*changed, page]:
        print(f"emds-lab-results: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
