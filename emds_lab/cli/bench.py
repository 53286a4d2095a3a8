"""``emds-lab-bench``: run benchmarks and print their figures as JSON.

Each benchmark is a module ``emds_lab.bench.<name>`` with ``run(quick: bool) -> dict``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import sys

import numpy as np

from emds_lab.args import ArgumentParser
from emds_lab.tasks.errors import strict_json

BENCHMARKS = ["ds", "gp", "fit", "log", "learning", "sim", "pf", "field", "trial", "rate",
              "reseed", "drill", "stop", "commit", "lasa", "learning_draws", "learning_spread",
              "learning_bound", "sweep", "study", "startup"]
#: The benchmarks that take ``--seeds`` / ``--check-csv`` (passed to their ``run``).
RANGE_OPTIONS = {"commit": ("seeds", "check_csv"), "learning_draws": ("seeds",),
                 "learning_bound": ("seeds",)}


def _load() -> list[float]:
    """The 1-, 5- and 15-minute load averages (the machine is shared: figures move with it)."""
    return [round(x, 2) for x in os.getloadavg()]


def _seed_range(text: str) -> tuple[int, int]:
    """``FIRST:STOP`` as a pair of ints with 0 <= FIRST < STOP (numpy seeds are >= 0)."""
    try:
        first, stop = (int(part) for part in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected FIRST:STOP, e.g. 6000:6050") from None
    if first < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: seeds are non-negative integers")
    if not first < stop:
        raise argparse.ArgumentTypeError(f"{text!r}: FIRST must be less than STOP")
    return first, stop


def _options(args: argparse.Namespace, name: str) -> dict:
    """The range options given on the command line that benchmark ``name`` takes."""
    return {k: getattr(args, k) for k in RANGE_OPTIONS.get(name, ())
            if getattr(args, k) is not None}


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="emds-lab-bench", description=__doc__)
    parser.add_argument("names", nargs="*", default=[], metavar="NAME",
                        help=f"benchmarks to run (default: all of {', '.join(BENCHMARKS)})")
    parser.add_argument("--quick", action="store_true", help="smaller sizes, for a smoke test")
    parser.add_argument("--seeds", type=_seed_range, default=None, metavar="FIRST:STOP",
                        help="seed range for the benchmarks that take one (commit, "
                             "learning_draws, learning_bound): seeds FIRST..STOP-1, e.g. 6000:6050")
    parser.add_argument("--check-csv", default=None, metavar="CSV",
                        help="commit: compare the trials' outcomes with a results page's "
                             "per-trial CSV (docs/results/exp1_mode_trials.csv)")
    args = parser.parse_args(argv)
    names = args.names or BENCHMARKS
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        parser.error(f"unknown benchmark(s) {unknown}; choose from {BENCHMARKS}")
    options = {k: v for k, v in (("seeds", args.seeds), ("check_csv", args.check_csv))
               if v is not None}
    for name in names:  # before any runs: a refused option fails at once
        refused = [k for k in options if k not in RANGE_OPTIONS.get(name, ())]
        if refused:
            parser.error(f"benchmark {name!r} takes no "
                         + ", ".join("--" + k.replace("_", "-") for k in refused))
    if args.check_csv is not None:  # a bad file fails now, not after minutes of trials
        from emds_lab.bench.commit import read_outcomes
        try:
            read_outcomes(args.check_csv)
        except ValueError as err:
            parser.error(f"--check-csv: {err}")
    try:
        return _run(names, args)
    except KeyboardInterrupt:
        print("emds-lab-bench: interrupted; no figures written", file=sys.stderr)
        return 130


def _run(names: list[str], args: argparse.Namespace) -> int:
    """Run the benchmarks ``names`` and print their figures as one JSON document."""
    out = {"machine": {"python": platform.python_version(), "cpu": platform.processor() or
                       platform.machine(), "numpy": np.__version__,
                       "cpus": os.cpu_count(), "load_average_start": _load()}}
    for name in names:
        try:
            module = importlib.import_module(f"emds_lab.bench.{name}")
        except ModuleNotFoundError as err:
            out[name] = {"error": f"not available: {err}"}
            continue
        out[name] = module.run(quick=args.quick, **_options(args, name))
    out["machine"]["load_average_end"] = _load()
    # strict JSON: a figure that is not finite (NaN, inf) is written as null
    plain = json.loads(json.dumps(out, default=float))
    json.dump(strict_json(plain), sys.stdout, indent=2, allow_nan=False)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
