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

from emds_lab.tasks.errors import strict_json

BENCHMARKS = ["ds", "log", "learning", "sim", "pf", "field", "trial", "rate", "reseed", "drill",
              "stop", "sweep", "study", "startup"]


def _load() -> list[float]:
    """The 1-, 5- and 15-minute load averages (the machine is shared: figures move with it)."""
    return [round(x, 2) for x in os.getloadavg()]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="emds-lab-bench", description=__doc__)
    parser.add_argument("names", nargs="*", default=[], metavar="NAME",
                        help=f"benchmarks to run (default: all of {', '.join(BENCHMARKS)})")
    parser.add_argument("--quick", action="store_true", help="smaller sizes, for a smoke test")
    args = parser.parse_args(argv)
    names = args.names or BENCHMARKS
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        parser.error(f"unknown benchmark(s) {unknown}; choose from {BENCHMARKS}")
    out = {"machine": {"python": platform.python_version(), "cpu": platform.processor() or
                       platform.machine(), "numpy": np.__version__,
                       "cpus": os.cpu_count(), "load_average_start": _load()}}
    for name in names:
        try:
            module = importlib.import_module(f"emds_lab.bench.{name}")
        except ModuleNotFoundError as err:
            out[name] = {"error": f"not available: {err}"}
            continue
        out[name] = module.run(quick=args.quick)
    out["machine"]["load_average_end"] = _load()
    # strict JSON: a figure that is not finite (NaN, inf) is written as null
    plain = json.loads(json.dumps(out, default=float))
    json.dump(strict_json(plain), sys.stdout, indent=2, allow_nan=False)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
