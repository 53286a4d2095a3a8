"""``emds-lab-bench --against REV``: the benchmark runs in a temporary git worktree of REV and
here, both printed side by side with ratios; the worktree is gone afterwards, also after
Ctrl-C; a checkout that is not git's or an unknown REV is one line, exit 2."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import emds_lab
from emds_lab.cli import bench as cli

SOURCE = Path(emds_lab.__file__).resolve().parents[1]
needs_git = pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=repo, capture_output=True, text=True,
                          check=True).stdout


@pytest.fixture(scope="module")
def repo(tmp_path_factory) -> Path:
    """A git repository of this emds_lab's code (the package and its configs), one commit."""
    if not (SOURCE / "conf").is_dir():
        pytest.skip(f"{SOURCE} is not a source checkout (no conf/ beside emds_lab/)")
    root = tmp_path_factory.mktemp("against") / "repo"
    root.mkdir()
    for part in ("emds_lab", "conf"):
        shutil.copytree(SOURCE / part, root / part,
                        ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    _git(root, "init", "-q")
    _git(root, "add", "-A")
    _git(root, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "code")
    return root


def _bench(repo: Path, tmp: Path, *args: str) -> subprocess.CompletedProcess:
    tmp.mkdir(exist_ok=True)
    env = {**os.environ, "PYTHONPATH": str(repo), "TMPDIR": str(tmp), "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, "-m", "emds_lab.cli.bench", *args], cwd=repo,
                          env=env, capture_output=True, text=True, timeout=300)


@needs_git
def test_against_head_prints_both_sides_and_removes_the_worktree(repo, tmp_path):
    proc = _bench(repo, tmp_path / "tmp", "--against", "HEAD", "ds", "--quick")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith(f"# here: {repo}; HEAD: ")
    assert lines[1].split() == ["figure", "here", "HEAD", "HEAD", "/", "here"]
    rows = {line.split()[0]: line.split()[1:] for line in lines[2:]}
    assert rows["ds.batch_points"] == ["10000", "10000"]  # not a timing: no ratio
    here, there, ratio = rows["ds.d2.velocity_batch_s"]
    assert float(ratio) == pytest.approx(float(there) / float(here), rel=0.01)
    assert len(_git(repo, "worktree", "list").splitlines()) == 1
    assert list((tmp_path / "tmp").iterdir()) == []


@needs_git
def test_an_unknown_revision_is_one_line_exit_2(repo, tmp_path):
    proc = _bench(repo, tmp_path / "tmp", "--against", "no-such-rev", "ds")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == (f"emds-lab-bench: --against: unknown revision 'no-such-rev' in "
                           f"{repo}\n")


def test_a_checkout_that_is_not_git_is_one_line_exit_2(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(cli, "CHECKOUT", tmp_path)
    assert cli.main(["--against", "HEAD", "ds"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err == f"emds-lab-bench: --against: {tmp_path} is not a git checkout\n"


@needs_git
def test_ctrl_c_removes_the_worktree(repo, monkeypatch, tmp_path, capsys):
    seen = []

    def interrupted(checkout, name, quick, side):
        seen.append(checkout)
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "CHECKOUT", repo)
    monkeypatch.setattr(cli, "_run_at", interrupted)
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    assert cli.main(["--against", "HEAD", "ds"]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert seen == [repo]
    assert len(_git(repo, "worktree", "list").splitlines()) == 1
    assert list(tmp_path.iterdir()) == []
