"""Start-up cost of ``emds-lab``: ``--help`` and config errors, as a user meets them.

Each case is a fresh ``python -m emds_lab.cli.main ...`` subprocess (cwd = the checkout,
``PYTHONPATH`` = the checkout); the figure is the median wall time of ``repeat`` runs.
``python_pass_s`` is the interpreter alone. To compare with another commit, run
``emds-lab-bench --against REV startup``.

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


def _wall(args: list[str]) -> tuple[float, int]:
    env = {**os.environ, "PYTHONPATH": str(CHECKOUT), "CI": "true", "MPLBACKEND": "Agg"}
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, *args], cwd=CHECKOUT, env=env,
                          capture_output=True, timeout=120)
    return time.perf_counter() - start, proc.returncode


def run(quick: bool = False) -> dict:
    """The ``startup`` benchmark of ``emds-lab-bench``: ``<case>_s`` (median wall seconds)
    and ``<case>_exit_code`` per case; ``quick``: 3 runs of each instead of 7."""
    repeat = 3 if quick else 7
    out: dict = {"repeat": repeat, "checkout": str(CHECKOUT)}
    samples: dict[str, list[float]] = {}
    for _ in range(repeat):
        samples.setdefault("python_pass_s", []).append(_wall(["-c", "pass"])[0])
        for case, argv in CASES.items():
            wall, code = _wall(["-m", "emds_lab.cli", *argv])
            samples.setdefault(f"{case}_s", []).append(wall)
            out[f"{case}_exit_code"] = code
    for key, values in samples.items():
        out[key] = round(statistics.median(values), 3)
    return out


__all__ = ["CASES", "run"]
