"""Start-up cost of ``emds-lab``: ``--help`` and config errors, as a user meets them.

Each case is a fresh ``python -m emds_lab.cli.main ...`` subprocess (cwd = the checkout,
``PYTHONPATH`` = the checkout); the figure is the median wall time of ``repeat`` runs.
With ``EMDS_BENCH_BASELINE=/path/to/older/checkout`` the same cases also run against that
checkout, alternating with this one (so machine load hits both alike), and
``*_speedup`` = baseline median / this median. ``python_pass_s`` is the interpreter alone.

Cases: ``help`` (``--help``), ``unknown_option`` (``task=nope``: Hydra cannot compose),
``wrong_type`` (``seed=abc``: the schema rejects it), ``task_value`` (``task.duration=-1``:
the task's own check, after composing).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

CHECKOUT = Path(__file__).resolve().parents[2]
CASES = {
    "help": ["--help"],
    "unknown_option": ["task=nope"],
    "wrong_type": ["seed=abc"],
    "task_value": ["task.duration=-1"],
}


def _wall(args: list[str], checkout: Path) -> tuple[float, int]:
    env = {**os.environ, "PYTHONPATH": str(checkout), "CI": "true", "MPLBACKEND": "Agg"}
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, *args], cwd=checkout, env=env,
                          capture_output=True, timeout=120)
    return time.perf_counter() - start, proc.returncode


def run(quick: bool = False) -> dict:
    repeat = 3 if quick else 7
    baseline = os.environ.get("EMDS_BENCH_BASELINE")
    checkouts = {"": CHECKOUT}
    if baseline:
        checkouts["baseline_"] = Path(baseline).resolve()
    out: dict = {"repeat": repeat, "checkout": str(CHECKOUT), "baseline": baseline}
    samples: dict[str, list[float]] = {}
    for _ in range(repeat):
        for label, checkout in checkouts.items():
            samples.setdefault(f"{label}python_pass_s", []).append(
                _wall(["-c", "pass"], checkout)[0])
            for case, argv in CASES.items():
                wall, code = _wall(["-m", "emds_lab.cli.main", *argv], checkout)
                samples.setdefault(f"{label}{case}_s", []).append(wall)
                out[f"{label}{case}_exit_code"] = code
    for key, values in samples.items():
        out[key] = round(statistics.median(values), 3)
    if baseline:
        for case in ("python_pass", *CASES):
            out[f"{case}_speedup"] = round(out[f"baseline_{case}_s"] / out[f"{case}_s"], 2)
    return out


__all__ = ["CASES", "run"]
