"""Study sweeps of the results page: seed ranges, the sweeps already run, their commit.

:func:`run_study` runs (or resumes) ``emds-lab -m experiment=...`` into a fixed
directory; :func:`chunks` finds the sweeps already run inside a seed range and the seeds
none of them covers; :func:`completed_runs` and :func:`numerics_of` read what the trials
left.
"""

from __future__ import annotations

import logging
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from emds_lab.sweep.runs import Run, find_runs

log = logging.getLogger(__name__)


@dataclass
class Seeds:
    """A half-open seed range ``start:stop``."""

    start: int
    stop: int

    @classmethod
    def parse(cls, text: str) -> Seeds:
        head, sep, tail = str(text).partition(":")
        try:
            start, stop = int(head), int(tail)
        except ValueError:
            raise ValueError(f"--seeds {text!r}: expected START:STOP (e.g. 1000:1050)") from None
        if not sep or stop <= start or start < 0:
            raise ValueError(f"--seeds {text!r}: expected 0 <= START < STOP")
        return cls(start, stop)

    def __str__(self) -> str:
        return f"{self.start}:{self.stop}"

    @property
    def hydra(self) -> str:
        return f"range({self.start},{self.stop})"


def git_commit(repo: Path) -> str:
    """``HEAD``'s hash (with ``+dirty`` for uncommitted changes outside ``docs/``, where
    this command writes its own page and figures), or ``unknown``."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=repo,
                              capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                                ".", ":(exclude)docs"],
                               cwd=repo, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty.strip() else "")


def chunks(root: Path, prefix: str, seeds: Seeds) -> tuple[list[Path], list[Seeds]]:
    """The sweep directories ``<prefix>_<a>_<b>`` under ``root`` inside ``seeds`` (already
    run, reused), and the seed ranges of ``seeds`` none of them covers (to run)."""
    found: list[tuple[int, int, Path]] = []
    for path in root.glob(f"{prefix}_*_*") if root.is_dir() else []:
        head, _, tail = path.name[len(prefix) + 1:].partition("_")
        if head.isdigit() and tail.isdigit():
            a, b = int(head), int(tail)
            if seeds.start <= a < b <= seeds.stop:
                found.append((a, b, path))
    found.sort()
    kept, missing, at = [], [], seeds.start
    for a, b, path in found:
        if a < at:
            continue  # overlaps one already kept
        if a > at:
            missing.append(Seeds(at, a))
        kept.append(path)
        at = b
    if at < seeds.stop:
        missing.append(Seeds(at, seeds.stop))
    return kept, missing


def sweep_finished(sweep_dir: Path) -> bool:
    """Every trial the sweep launched completed."""
    from emds_lab.sweep.runs import expected_trials

    expected = expected_trials(sweep_dir)
    return expected is not None and len(completed_runs(sweep_dir)) >= expected


def record_commit(sweep_dir: Path, commit: str) -> None:
    """Note in the sweep directory the commit its trials ran on (``COMMIT``)."""
    sweep_dir.mkdir(parents=True, exist_ok=True)
    (sweep_dir / "COMMIT").write_text(commit + "\n")


def recorded_commit(sweep_dir: Path, default: str) -> str:
    path = sweep_dir / "COMMIT"
    return path.read_text().strip() if path.is_file() else default


def run_study(overrides: list[str], sweep_dir: Path, jobs: int) -> int:
    """Run (or resume) ``emds-lab -m OVERRIDES`` into ``sweep_dir``; its exit code."""
    cmd = [sys.executable, "-m", "emds_lab.cli", "-m", *overrides,
           f"hydra.sweep.dir={sweep_dir}", f"hydra.launcher.n_jobs={jobs}"]
    log.info("running %s", " ".join(cmd))
    return subprocess.run(cmd, check=False).returncode


def completed_runs(sweep_dirs: Path | list[Path]) -> list[Run]:
    dirs = sweep_dirs if isinstance(sweep_dirs, list) else [sweep_dirs]
    runs = [r for d in dirs for r in find_runs(d)]
    left = [r for r in runs if r.status != "completed"]
    if left:
        log.warning("%d of %d runs left out, not completed (e.g. %s: %s)", len(left), len(runs),
                    left[0].path, left[0].status)
    return [r for r in runs if r.status == "completed"]


def numerics_of(runs: list[Run], sample: int = 3) -> str | None:
    """The floating-point code paths the runs' logs record (``numerics`` in the ``run``
    metadata, :mod:`emds_lab.numerics`), from the first and last ``sample`` runs with a
    log; None if none records them. Differing records are all listed."""
    import json

    from emds_lab.log import read_run

    seen: list[str] = []
    logged = [r for r in runs if (r.path / "run.mcap").is_file()]
    for r in logged[:sample] + logged[-sample:]:
        try:
            record = json.loads(read_run(r.path).metadata.get("run", {}).get("numerics", ""))
        except (ValueError, OSError):
            continue
        text = (f"OpenBLAS {'/'.join(record.get('openblas_core') or ['?'])}, numpy SIMD "
                f"{'/'.join(record.get('numpy_simd') or ['baseline'])}"
                f"{' (pinned)' if record.get('pinned') else ' (not pinned)'}")
        if text not in seen:
            seen.append(text)
    return "; ".join(seen) or None
