"""Regenerate the shipped teacher / demonstration sample files from their recorded seeds.

::

    python -m emds_lab.experiments.teachers all            # rewrite emds_lab/data/*.npz
    python -m emds_lab.experiments.teachers exp1 --check   # regenerate into a temporary
                                                           # directory, compare bit for bit
    python -m emds_lab.experiments.teachers all --check --first 1   # the first run of each
                                                           # file against the file's head

Each file is made by running its teaching task (``emds-lab task=...``) once per recorded
run, then concatenating the runs' ``(s, h)`` samples in that order. The runs are listed in
:data:`RECIPES` and written into the file itself (arrays ``seeds``, ``offsets`` and
``command``), so a file says how to make it again. The files are written with a fixed zip
timestamp (:func:`write_npz`): same runs, same bytes.
"""

from __future__ import annotations

import hashlib
import logging
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from emds_lab.learning.activation_learning import load_activation_samples

log = logging.getLogger(__name__)
DATA = Path(__file__).resolve().parents[1] / "data"


@dataclass(frozen=True)
class Recipe:
    """How one shipped file is made: the task, its runs (seed, optional demo offset), the
    samples file each run writes and the thinning ``every`` applied when merging."""

    task: str
    seeds: tuple[int, ...]
    samples_file: str
    offsets: tuple[float, ...] = ()
    every: int = 1
    overrides: tuple[str, ...] = ()


RECIPES: dict[str, tuple[str, Recipe]] = {
    "exp1": ("exp1_teacher_samples.npz",
             # recorded with the live clone queries, the filter's measurement model before
             # the distance field became the default, and before the filter re-seeded at a
             # bottleneck (reseed_ess): pinned, so the file stays reproducible
             Recipe("teach_hs_exp1", tuple(range(100, 108)), "teacher_samples.npz",
                    overrides=("estimator.measurement=live", "estimator.reseed_ess=0.0",
                               "estimator.recovery_candidates=3000"))),
    "exp2a_teacher": ("exp2a_teacher_samples.npz",
                      Recipe("teach_avoid_over", (100, 101, 102), "teach_avoid_over_samples.npz")),
    "exp2a_demo": ("exp2a_demo_samples.npz",
                   Recipe("demo_avoid_over", (100, 101, 102), "demo_avoid_over_samples.npz")),
    "exp2b_demo": ("exp2b_demo_samples.npz",
                   Recipe("demo_navigate_angle", (100,) * 8, "demo_navigate_angle_samples.npz",
                          offsets=(-0.045, -0.03, -0.015, -0.005, 0.005, 0.015, 0.03, 0.045))),
}


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> Path:
    """``np.savez`` with a fixed member timestamp and order, so equal arrays give equal
    bytes (``np.savez`` stamps the current time)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED) as zf:
        for name in sorted(arrays):
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            with zf.open(info, "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, np.asanyarray(arrays[name]), allow_pickle=False)
    return path


def command_of(name: str) -> str:
    return f"python -m emds_lab.experiments.teachers {name}"


def run_recipe(name: str, work: Path, out: Path, first: int | None = None) -> Path:
    """Run the teaching runs of ``RECIPES[name]`` (only the ``first`` ones if given) under
    ``work`` and write ``out``."""
    _, recipe = RECIPES[name]
    if first is not None:
        recipe = Recipe(recipe.task, recipe.seeds[:first], recipe.samples_file,
                        recipe.offsets[:first], recipe.every, recipe.overrides)
    S, H = [], []
    offsets = recipe.offsets or (None,) * len(recipe.seeds)
    for k, (seed, offset) in enumerate(zip(recipe.seeds, offsets)):
        run_dir = work / f"{name}_{k}"
        cmd = [sys.executable, "-m", "emds_lab.cli", f"task={recipe.task}", f"seed={seed}",
               "log.enabled=false", f"hydra.run.dir={run_dir}", *recipe.overrides]
        if offset is not None:
            cmd.append(f"task.demo_offset={offset}")
        log.info("%s run %d/%d: %s", name, k + 1, len(recipe.seeds), " ".join(cmd[2:]))
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed (exit {proc.returncode}):\n"
                               f"{proc.stderr[-2000:]}")
        s, h = load_activation_samples(run_dir / recipe.samples_file)
        S.append(s[:: recipe.every])
        H.append(h[:: recipe.every])
    arrays = {"s": np.concatenate(S), "h": np.concatenate(H),
              "seeds": np.asarray(recipe.seeds, dtype=np.int64),
              "offsets": np.asarray(recipe.offsets, dtype=float),
              "command": np.asarray(command_of(name))}
    return write_npz(out, arrays)


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def same_head(new: Path, shipped: Path) -> bool:
    """The samples of ``new`` are the first rows of ``shipped``, byte for byte."""
    with np.load(new, allow_pickle=False) as a, np.load(shipped, allow_pickle=False) as b:
        n = a["h"].size
        return n > 0 and all(a[k].tobytes() == b[k][:n].tobytes() for k in ("s", "h"))


def main(argv: list[str] | None = None) -> int:
    from emds_lab.args import ArgumentParser

    parser = ArgumentParser(prog="python -m emds_lab.experiments.teachers",
                            description=__doc__.splitlines()[0])
    parser.add_argument("name", choices=[*RECIPES, "all"])
    parser.add_argument("--out", type=Path, default=DATA, help="directory (default: the "
                        "package's emds_lab/data)")
    parser.add_argument("--check", action="store_true", help="regenerate into a temporary "
                        "directory and compare with the shipped file byte for byte")
    parser.add_argument("--first", type=int, default=None, metavar="N",
                        help="with --check: only the first N runs of each file, compared with "
                             "the head of the shipped samples (s and h bytes)")
    args = parser.parse_args(argv)
    if args.first is not None and args.first < 1:
        parser.error(f"--first {args.first}: expected >= 1")
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    names = list(RECIPES) if args.name == "all" else [args.name]
    code = 0
    with tempfile.TemporaryDirectory(prefix="emds_teachers_") as tmp:
        for name in names:
            file_name, _ = RECIPES[name]
            target = (Path(tmp) / "out" / file_name) if args.check else args.out / file_name
            path = run_recipe(name, Path(tmp), target, args.first if args.check else None)
            if args.check and args.first is not None:
                same = same_head(path, DATA / file_name)
                print(f"{file_name}: first {args.first} run(s) "
                      f"{'identical' if same else 'DIFFER'} to the head of the shipped file")
                code |= 0 if same else 1
            elif args.check:
                same = digest(path) == digest(DATA / file_name)
                print(f"{file_name}: {'identical' if same else 'DIFFERS'} "
                      f"(sha256 {digest(path)[:16]})")
                code |= 0 if same else 1
            else:
                print(f"{path}: {len(np.load(path)['h'])} samples, sha256 {digest(path)[:16]}")
    return code


if __name__ == "__main__":
    sys.exit(main())
