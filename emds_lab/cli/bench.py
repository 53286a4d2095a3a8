"""``emds-lab-bench``: run benchmarks and print their figures as JSON.

Each benchmark is a module ``emds_lab.bench.<name>`` with ``run(quick: bool) -> dict``.
With ``--against REV`` the benchmarks also run at git revision REV (checked out into a
temporary git worktree, removed at the end), alternating with this checkout, and the two
sets of figures are printed side by side with the ratio REV / here of each timing figure.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from emds_lab.args import ArgumentParser
from emds_lab.tasks.errors import strict_json

BENCHMARKS = ["ds", "log", "sim", "pf", "trial", "learning", "lasa", "sweep", "study",
              "startup"]
#: The checkout this ``emds_lab`` is imported from (the ``here`` of ``--against``).
CHECKOUT = Path(__file__).resolve().parents[2]
#: Endings of the figure names ``--against`` gives a ratio for (durations and rates).
TIMING_SUFFIXES = ("_s", "_ms", "_us", "_per_s")
#: ``--protocol`` of the lasa benchmark (:mod:`emds_lab.bench.lasa`).
PROTOCOLS = ("own", "ds-opt")


def _load() -> list[float]:
    """The 1-, 5- and 15-minute load averages (the machine is shared: figures move with it)."""
    return [round(x, 2) for x in os.getloadavg()]


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="emds-lab-bench", description=__doc__)
    parser.add_argument("names", nargs="*", default=[], metavar="NAME",
                        help=f"benchmarks to run (default: all of {', '.join(BENCHMARKS)})")
    parser.add_argument("--quick", action="store_true", help="smaller sizes, for a smoke test")
    parser.add_argument("--against", default=None, metavar="REV",
                        help="also run the benchmarks at git revision REV (a commit, branch "
                             "or tag of this checkout) and print both with ratios REV / here")
    parser.add_argument("--rounds", type=_positive, default=1, metavar="N",
                        help="with --against: alternate here and REV N times; each figure "
                             "is the median of its N runs (default 1)")
    parser.add_argument("--protocol", choices=PROTOCOLS, default="own",
                        help="lasa only: the project's protocol (own, default) or ds-opt's, "
                             "beside the published SEDS figures")
    args = parser.parse_args(argv)
    names = args.names or BENCHMARKS
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        parser.error(f"unknown benchmark(s) {unknown}; choose from {BENCHMARKS}")
    if args.rounds != 1 and args.against is None:
        parser.error("--rounds needs --against")
    if args.protocol != "own" and names != ["lasa"]:
        parser.error(f"--protocol {args.protocol} is for the lasa benchmark alone, got {names}")
    try:
        if args.against is not None:
            return _against(args.against, names, args.quick, args.rounds)
        return _run(names, args.quick, args.protocol)
    except _Refused as err:
        print(f"emds-lab-bench: {err}", file=sys.stderr)
        return 2
    except _Failed as err:
        print(f"emds-lab-bench: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("emds-lab-bench: interrupted; no figures written", file=sys.stderr)
        return 130


def _positive(text: str) -> int:
    """A positive integer (``--rounds``)."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a positive integer")
    return value


def _run(names: list[str], quick: bool, protocol: str = "own") -> int:
    """Run the benchmarks ``names`` and print their figures as one JSON document
    (``protocol``: the lasa benchmark's)."""
    out = {"machine": {"python": platform.python_version(), "cpu": platform.processor() or
                       platform.machine(), "numpy": np.__version__,
                       "cpus": os.cpu_count(), "load_average_start": _load()}}
    for name in names:
        try:
            module = importlib.import_module(f"emds_lab.bench.{name}")
        except ModuleNotFoundError as err:
            out[name] = {"error": f"not available: {err}"}
            continue
        out[name] = (module.run(quick=quick, protocol=protocol) if name == "lasa"
                     else module.run(quick=quick))
    out["machine"]["load_average_end"] = _load()
    # strict JSON: a figure that is not finite (NaN, inf) is written as null
    plain = json.loads(json.dumps(out, default=float))
    json.dump(strict_json(plain), sys.stdout, indent=2, allow_nan=False)
    print()
    return 0


class _Refused(Exception):
    """Bad input to ``--against`` (exit 2)."""


class _Failed(Exception):
    """A benchmark run under ``--against`` failed (exit 1)."""


def _git(*args: str) -> subprocess.CompletedProcess:
    """``git ARGS`` in :data:`CHECKOUT`, its output captured."""
    return subprocess.run(["git", *args], cwd=CHECKOUT, capture_output=True, text=True)


def _against(rev: str, names: list[str], quick: bool, rounds: int) -> int:
    """Run ``names`` here and at ``rev`` alternately, ``rounds`` times, and print both."""
    if shutil.which("git") is None:
        raise _Refused("--against: git is not installed")
    top = _git("rev-parse", "--show-toplevel")
    if top.returncode != 0 or Path(top.stdout.strip()).resolve() != CHECKOUT:
        raise _Refused(f"--against: {CHECKOUT} is not a git checkout")
    commit = _git("rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}")
    if commit.returncode != 0:
        raise _Refused(f"--against: unknown revision {rev!r} in {CHECKOUT}")
    sha = commit.stdout.strip()
    tmp = Path(tempfile.mkdtemp(prefix="emds_bench_against_"))
    there = tmp / "checkout"
    try:
        added = _git("worktree", "add", "--detach", str(there), sha)
        if added.returncode != 0:
            raise _Refused(f"--against: cannot check out {rev!r}: "
                           + (added.stderr.strip().splitlines() or ["git worktree add failed"])[-1])
        sides = {"here": CHECKOUT, rev: there}
        runs: dict[str, dict[str, list[dict]]] = {n: {side: [] for side in sides} for n in names}
        for name in names:
            for _ in range(rounds):
                for side, checkout in sides.items():
                    print(f"emds-lab-bench: {name} at {side} ...", file=sys.stderr, flush=True)
                    runs[name][side].append(_run_at(checkout, name, quick, side))
        print(f"# here: {CHECKOUT}; {rev}: {sha[:12]}; {'quick, ' if quick else ''}"
              f"{rounds} round(s), medians")
        for name in names:
            here, other = (_median(runs[name][side]) for side in sides)
            print(_table(name, rev, here, other))
    finally:
        _git("worktree", "remove", "--force", str(there))
        shutil.rmtree(tmp, ignore_errors=True)
        _git("worktree", "prune")
    return 0


def _run_at(checkout: Path, name: str, quick: bool, side: str) -> dict:
    """The figures of benchmark ``name`` run by the ``emds_lab`` of ``checkout``."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(checkout)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])}
    cmd = [sys.executable, "-m", "emds_lab.cli.bench", name] + (["--quick"] if quick else [])
    proc = subprocess.run(cmd, cwd=checkout, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
        raise _Failed(f"--against: benchmark {name!r} failed at {side}: {last}")
    try:
        return json.loads(proc.stdout)[name]
    except (ValueError, KeyError):
        raise _Failed(f"--against: benchmark {name!r} at {side} printed no figures for "
                      f"{name!r}") from None


def _leaves(figures, prefix: str = "") -> dict:
    """The figures of a nested dict as ``{"a.b.c": value}``."""
    if isinstance(figures, dict):
        out: dict = {}
        for key, value in figures.items():
            out.update(_leaves(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: figures}


def _median(runs: list[dict]) -> dict:
    """Per figure, the median over ``runs`` for numbers, the first run's value otherwise."""
    flat = [_leaves(r) for r in runs]
    out = {}
    for key, value in flat[0].items():
        values = [f.get(key) for f in flat]
        numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        out[key] = statistics.median(values) if numbers and len(values) > 1 else value
    return out


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _ratio(key: str, here, other) -> str:
    """``other / here`` for a timing figure with two positive numbers, else empty."""
    if key.endswith(TIMING_SUFFIXES) and _number(here) and _number(other) and here > 0:
        return f"{other / here:.3g}"
    return ""


def _cell(value) -> str:
    if _number(value) and not isinstance(value, int):
        return f"{value:.4g}"
    return json.dumps(value) if not isinstance(value, str) else value


def _table(name: str, rev: str, here: dict, other: dict) -> str:
    """Both sets of figures side by side, one row per figure of either."""
    keys = list(here) + [k for k in other if k not in here]
    rows = [(f"{name}.{k}", _cell(here.get(k, "-")), _cell(other.get(k, "-")),
             _ratio(k, here.get(k), other.get(k))) for k in keys]
    rows.insert(0, ("figure", "here", rev, f"{rev} / here"))
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows)


if __name__ == "__main__":
    sys.exit(main())
