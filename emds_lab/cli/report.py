"""``emds-lab-report``: tables, tests and box plots of a sweep directory (or two, compared).

::

    emds-lab-report runs/multirun/2026-12-14/12-00-00
    emds-lab-report SWEEP_A --compare SWEEP_B --labels before,after --out cmp/
    emds-lab-report SWEEP --preset exp1_paper          # conf/report/exp1_paper.yaml
    emds-lab-report SWEEP --metrics grasped,time_to_reach --contrast condition \\
        --reference paper.yaml
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from emds_lab.args import ArgumentParser
from emds_lab.sweep.preset import find_preset, load_preset
from emds_lab.sweep.report import analyse, write_report


def _parser() -> argparse.ArgumentParser:
    p = ArgumentParser(
        prog="emds-lab-report",
        description="Summarise the runs of an emds-lab -m sweep: report.md, summary.csv, "
                    "tests.csv and box plots. Works on partial sweeps.")
    p.add_argument("sweep_dir", type=Path, help="sweep directory (hydra.sweep.dir)")
    p.add_argument("--compare", type=Path, metavar="OTHER_SWEEP_DIR",
                   help="a second sweep to compare side by side (tests between the sweeps)")
    p.add_argument("--labels", metavar="A,B", help="names of the two sweeps when comparing")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="output directory (default: SWEEP_DIR/report, or "
                        "SWEEP_DIR/report_vs_<OTHER> when comparing)")
    p.add_argument("--metrics", metavar="M1,M2", help="metrics to report (default: all "
                   "numeric and bool metrics of metrics.json)")
    p.add_argument("--group-by", metavar="K1,K2", help="group by these override keys only, "
                   "pooling over the other varying keys (default: every varying key but seed)")
    p.add_argument("--contrast", metavar="KEY", help="override key the tests compare across "
                   "(default: condition if it varies, the sweep when comparing, else the "
                   "first varying key)")
    p.add_argument("--preset", metavar="NAME|FILE", help="report preset (title, metrics, "
                   "contrast, reference values): a YAML file or a name in conf/report/; "
                   "default: the preset named like the runs' task, if any")
    p.add_argument("--reference", type=Path, metavar="FILE.yaml",
                   help="reference values to show beside ours (e.g. the paper's)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    dirs = [args.sweep_dir] + ([args.compare] if args.compare else [])
    labels = [s.strip() for s in args.labels.split(",")] if args.labels else None
    metrics = [m.strip() for m in args.metrics.split(",") if m.strip()] if args.metrics else None
    try:
        preset = None
        if args.preset:
            preset = find_preset(args.preset)
            if preset is None:
                raise FileNotFoundError(f"--preset {args.preset}: no such file, registered "
                                        "preset or shipped preset (emds_lab/sweep/presets/)")
        reference = None
        if args.reference:
            from_file = load_preset(args.reference)
            reference = from_file.reference
            if reference is None:
                raise ValueError(f"--reference {args.reference}: the file has no reference "
                                 "values (expected 'label' and 'values', or a 'reference' key)")
            preset = preset or from_file  # a full preset file brings its metrics and contrast
        group_by = [k.strip() for k in args.group_by.split(",")] if args.group_by else None
        rep = analyse(dirs, labels=labels, metrics=metrics, contrast=args.contrast,
                      preset=preset, reference=reference, group_by=group_by)
    except (FileNotFoundError, ValueError) as err:
        print(f"emds-lab-report: {err}", file=sys.stderr)
        return 2
    out = args.out or (args.sweep_dir / (f"report_vs_{args.compare.name}" if args.compare
                                         else "report"))
    paths = write_report(rep, out, plots=not args.no_plots)
    n, failed = len(rep.runs), rep.count("failed")
    print(f"emds-lab-report: {n} runs ({rep.count('completed')} completed, {failed} failed, "
          f"{rep.count('incomplete')} incomplete) -> {paths[0]}")
    for path in paths[1:]:
        print(f"  {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
