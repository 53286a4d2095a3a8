"""Find the runs of a sweep directory and read what each left: overrides, metrics, outcome.

A run is a directory holding ``.hydra/overrides.yaml`` (Hydra writes it before the task
starts). Its status is ``completed`` when ``metrics.json`` reads as a JSON object,
``failed`` when it holds ``error.txt`` (or its ``.trial.json`` says so), ``incomplete``
otherwise (killed, or still running).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from omegaconf import OmegaConf

from .progress import PRODUCT_SWEEPERS, count_trials
from .trial import ERROR_FILE, METRICS_FILE, read_status

#: Override keys that never define a group: replicates and bookkeeping.
NON_GROUP_KEYS = ("seed",)
NON_GROUP_PREFIXES = ("hydra.", "sweep.")
#: The group value of a key that a run does not override.
UNSET = "(default)"


@dataclass
class Run:
    """One run directory of a sweep."""

    path: Path
    overrides: dict[str, str]
    status: str  # "completed" | "failed" | "incomplete"
    metrics: dict[str, Any] = field(default_factory=dict)
    error: str | None = None
    sweep: str = ""  # label of the sweep it belongs to (set when comparing sweeps)

    @property
    def override_list(self) -> str:
        return " ".join(f"{k}={v}" for k, v in self.overrides.items())


def parse_overrides(lines: list[str]) -> dict[str, str]:
    """``["+a.b=1", "seed=3", "~x"]`` -> ``{"a.b": "1", "seed": "3"}`` (deletions dropped)."""
    out: dict[str, str] = {}
    for line in lines:
        text = str(line)
        if text.startswith("~"):
            continue
        key, sep, value = text.lstrip("+").partition("=")
        if sep:
            out[key.strip()] = value.strip()
    return out


def _error_message(path: Path) -> str | None:
    status = read_status(path)
    if status is not None and status.error:
        return status.error
    error = path / ERROR_FILE
    if error.is_file():
        lines = [ln for ln in error.read_text(errors="replace").splitlines() if ln.strip()]
        return lines[-1].strip() if lines else "error.txt is empty"
    return None


def read_run(path: Path) -> Run:
    """Read one run directory (see the module docstring for how its status is decided)."""
    raw = yaml.safe_load((path / ".hydra" / "overrides.yaml").read_text()) or []
    if not isinstance(raw, list):
        raise ValueError(f"{path / '.hydra' / 'overrides.yaml'}: expected a YAML list of "
                         f"'key=value' strings, got {type(raw).__name__}")
    run = Run(path, parse_overrides(raw), "incomplete")
    metrics_file = path / METRICS_FILE
    if metrics_file.is_file():
        try:
            metrics = json.loads(metrics_file.read_text())
        except ValueError:
            metrics = None
        if isinstance(metrics, dict):
            run.status, run.metrics = "completed", metrics
            return run
    status = read_status(path)
    if (path / ERROR_FILE).is_file() or (status is not None and status.status == "failed"):
        run.status, run.error = "failed", _error_message(path)
    return run


def find_runs(sweep_dir: str | Path, exclude: Path | None = None) -> list[Run]:
    """Every run under ``sweep_dir`` (any depth), sorted by Hydra job number then path.

    Parameters
    ----------
    sweep_dir : Path
    exclude : Path, optional
        A directory to leave out (the report's own output directory).
    """
    root = Path(sweep_dir)
    if not root.is_dir():
        raise FileNotFoundError(f"sweep directory {root} does not exist")
    runs = []
    for overrides in root.glob("**/.hydra/overrides.yaml"):
        path = overrides.parent.parent
        if exclude is not None and exclude.resolve() in (path.resolve(), *path.resolve().parents):
            continue
        if any(part.startswith(".") for part in path.relative_to(root).parts):
            continue  # e.g. .submitit
        runs.append(read_run(path))

    def order(run: Run) -> tuple[int, str]:
        head = run.path.name.split("_", 1)[0]
        return (int(head) if head.isdigit() else 1 << 30, str(run.path))

    return sorted(runs, key=order)


def expected_trials(sweep_dir: str | Path) -> int | None:
    """How many trials the sweep launched, from its ``multirun.yaml`` (None if unknown)."""
    path = Path(sweep_dir) / "multirun.yaml"
    if not path.is_file():
        return None
    try:
        cfg = OmegaConf.load(path)
        overrides = OmegaConf.to_container(cfg.hydra.overrides.task, resolve=False)
        sweeper = str(OmegaConf.select(cfg, "hydra.sweeper._target_", default=""))
        params = OmegaConf.select(cfg, "hydra.sweeper.params", default=None)
        params = OmegaConf.to_container(params, resolve=False) if params is not None else None
    except Exception:
        return None
    if not sweeper.endswith(PRODUCT_SWEEPERS):
        return None
    return count_trials([str(o) for o in overrides], params)


def group_keys(runs: list[Run]) -> tuple[list[str], dict[str, str]]:
    """Override keys whose value varies across ``runs`` (in order of first appearance), and
    the keys set to one value in every run (with that value). Seeds and ``hydra.*`` /
    ``sweep.*`` keys are neither."""
    seen: dict[str, set[str]] = {}
    for run in runs:
        for key, value in run.overrides.items():
            if key in NON_GROUP_KEYS or key.startswith(NON_GROUP_PREFIXES):
                continue
            seen.setdefault(key, set()).add(value)
    for run in runs:  # a key missing from some runs varies too
        for key in seen:
            if key not in run.overrides:
                seen[key].add(UNSET)
    varying = [k for k, values in seen.items() if len(values) > 1]
    fixed = {k: next(iter(v)) for k, v in seen.items() if len(v) == 1}
    return varying, fixed


__all__ = ["UNSET", "Run", "expected_trials", "find_runs", "group_keys", "parse_overrides",
           "read_run"]
