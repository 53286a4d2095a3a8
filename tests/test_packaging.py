"""A wheel built from the checkout runs from any folder, without the checkout.

The wheel is built from a copy of the project's sources (so the checkout gets no
``build/``), installed without its dependencies into a fresh virtual environment, which
reuses this environment's installed dependencies through a ``.pth`` line naming its
site-packages (a path line adds the folder to ``sys.path`` but runs none of the ``.pth``
files in it, so this environment's editable install of emds_lab stays out). The commands
then run from a temporary folder: the configs, the Hydra plugins and the data files must
all come from the wheel.
"""

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SOURCES = ["emds_lab", "hydra_plugins", "conf", "pyproject.toml", "setup.py", "README.md",
           "LICENSE"]


def _run(args: list, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES")}
    return subprocess.run([str(a) for a in args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env={**env, "MPLBACKEND": "Agg"})


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """A fresh virtual environment with the wheel installed (not editable); its bin/."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "build")
    for name in SOURCES:
        path = REPO / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=ignore)
        else:
            shutil.copy2(path, src / name)
    build = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                  "--quiet", "-w", tmp / "dist", src], cwd=tmp)
    assert build.returncode == 0, build.stderr[-3000:]
    (wheel,) = (tmp / "dist").glob("emds_lab-*.whl")
    venv = tmp / "venv"
    made = _run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=tmp)
    assert made.returncode == 0, made.stderr[-2000:]
    python = venv / "bin" / "python"
    site = Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                     cwd=tmp).stdout.strip())
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    install = _run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps",
                    "--quiet", wheel], cwd=tmp)
    assert install.returncode == 0, install.stderr[-3000:]
    return venv / "bin"


def test_the_wheel_holds_the_configs_and_data(installed, tmp_path):
    code = ("import emds_lab, json, hydra_plugins.emds_lab_plugins as plugins; "
            "from emds_lab import paths; "
            "print(json.dumps([emds_lab.__file__, str(paths.CONF_DIR), plugins.__file__]))")
    proc = _run([installed / "python", "-c", code], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    module, conf, plugins = (Path(p) for p in json.loads(proc.stdout))
    venv = installed.parent
    assert module.is_relative_to(venv) and plugins.is_relative_to(venv)
    assert conf == module.parent / "conf"
    shipped = {p.relative_to(REPO / "conf") for p in (REPO / "conf").rglob("*") if p.is_file()}
    assert shipped and shipped == {p.relative_to(conf) for p in conf.rglob("*") if p.is_file()}
    for folder in ("data", "sim/assets", "log/schemas"):
        ours = {p.relative_to(REPO / "emds_lab") for p in (REPO / "emds_lab" / folder).rglob("*")
                if p.is_file() and "__pycache__" not in p.parts}
        theirs = {p.relative_to(module.parent) for p in (module.parent / folder).rglob("*")
                  if p.is_file() and "__pycache__" not in p.parts}
        assert ours and ours == theirs, folder


@pytest.mark.slow
def test_the_installed_commands_run_from_any_folder(installed, tmp_path):
    proc = _run([installed / "emds-lab", "--help"], cwd=tmp_path, timeout=120)
    assert proc.returncode == 0 and "emds-lab" in proc.stdout, proc.stderr[-2000:]
    run = tmp_path / "run"
    proc = _run([installed / "emds-lab", "task=fig1a", "task.plot=false", f"hydra.run.dir={run}"],
                cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads(proc.stdout.splitlines()[-1])["converged"] is True
    proc = _run([installed / "emds-lab-replay", run / "run.mcap", "--check", "--json"],
                cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    # a task of the user's own, composed with the shipped groups
    mine = tmp_path / "my_configs" / "task"
    mine.mkdir(parents=True)
    (mine / "slow_spiral.yaml").write_text(
        "# @package _global_\ndefaults:\n  - /task/rollout_schema@task\n  - override /od: linear\n"
        "  - override /plant: kinematic\n  - _self_\n"
        "task: {name: slow_spiral, duration: 2.0, x0: [1.0, -0.5], plot: false}\n")
    proc = _run([installed / "emds-lab", "--config-dir", tmp_path / "my_configs",
                 "task=slow_spiral", "log.enabled=false", f"hydra.run.dir={tmp_path / 'mine'}"],
                cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (tmp_path / "mine" / "metrics.json").is_file()
    # a sweep through the project's sweeper and launcher (hydra_plugins, from the wheel)
    sweep = tmp_path / "sweep"
    proc = _run([installed / "emds-lab", "-m", "task=fig1a", "task.plot=false", "seed=1,2",
                 "log.enabled=false", f"hydra.sweep.dir={sweep}", "hydra.launcher.n_jobs=1"],
                cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    trials = [json.loads(p.read_text()) for p in sweep.glob("*/metrics.json")]
    assert len(trials) == 2 and all(t["converged"] for t in trials)
    proc = _run([installed / "emds-lab-report", sweep, "--no-plots"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    proc = _run([installed / "emds-lab-bench", "ds", "--quick"], cwd=tmp_path)
    assert proc.returncode == 0 and "ds" in json.loads(proc.stdout), proc.stderr[-2000:]
    proc = _run([installed / "emds-lab-results", "--help"], cwd=tmp_path)
    assert proc.returncode == 0 and "--docs" in proc.stdout, proc.stderr[-2000:]


def test_an_installation_without_its_configs_is_one_line_and_exit_2(installed, tmp_path):
    code = "import emds_lab.paths as p; print(p.CONF_DIR)"
    conf = Path(_run([installed / "python", "-c", code], cwd=tmp_path).stdout.strip())
    hidden = conf.with_name("conf_hidden")
    conf.rename(hidden)
    try:
        proc = _run([installed / "emds-lab", "task=fig1a"], cwd=tmp_path, timeout=120)
    finally:
        hidden.rename(conf)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "config directory not found" in proc.stderr
    assert "Traceback" not in proc.stderr
