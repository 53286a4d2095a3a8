"""The package's layers and import bans, declared once as import-linter contracts
(``[tool.importlinter]`` in pyproject.toml), checked with ``lint-imports``: on the package
as it is, and on a copy with a forbidden import added to each contract."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CONTRACTS = ("layers", "model-alone")


def _lint(root: Path) -> subprocess.CompletedProcess:
    """``lint-imports`` on the package ``emds_lab`` found in ``root``, with the contracts of
    this checkout's pyproject.toml (``lint-imports`` puts its working folder on sys.path)."""
    program = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    assert program, "lint-imports not installed (pip install -e '.[test]')"
    return subprocess.run([program, "--config", str(REPO / "pyproject.toml"), "--no-cache"],
                          cwd=root, capture_output=True, text=True, timeout=300)


def test_the_package_keeps_every_contract():
    proc = _lint(REPO)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    kept = re.search(r"Contracts: (\d+) kept, (\d+) broken", proc.stdout)
    assert kept and kept.groups() == (str(len(CONTRACTS)), "0"), proc.stdout[-2000:]


@pytest.mark.parametrize("module, line, broken", [
    ("emds_lab/ds/__init__.py", "import emds_lab.tasks.runner", "emds_lab.ds is not allowed"),
    ("emds_lab/tasks/loop.py", "import emds_lab.experiments", "emds_lab.tasks is not allowed"),
    ("emds_lab/bench/__init__.py", "from emds_lab.cli import main", "emds_lab.bench is not"),
    ("emds_lab/signals/__init__.py", "import omegaconf", "emds_lab.signals is not allowed"),
])
def test_a_forbidden_import_breaks_a_contract(tmp_path, module, line, broken):
    shutil.copytree(REPO / "emds_lab", tmp_path / "emds_lab",
                    ignore=shutil.ignore_patterns("__pycache__", "*.npz"))
    path = tmp_path / module
    path.write_text(path.read_text() + f"\n{line}\n")
    proc = _lint(tmp_path)
    assert proc.returncode == 1 and broken in proc.stdout, proc.stdout[-3000:]
