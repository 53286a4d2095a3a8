"""``emds-lab --help`` and config errors import none of the heavy libraries or the tasks."""

import json
import subprocess
import sys

from tests.conftest import REPO, run_cli

HEAVY = ("pybullet", "sklearn", "matplotlib", "scipy", "filterpy", "foxglove", "numpy",
         "mcap", "emds_lab.tasks.runner", "emds_lab.experiments.exp1.search_grasp", "emds_lab.sim")

PROBE = """
import json, sys
heavy_names = json.loads(sys.argv[2])
sys.argv = ["emds-lab", *json.loads(sys.argv[1])]
from emds_lab.cli import main
try:
    main.main()
except SystemExit as exit:
    code = exit.code
else:
    code = 0
heavy = [m for m in heavy_names if m in sys.modules]
print(json.dumps({"code": code, "heavy": heavy}))
"""


def probe(*argv: str) -> dict:
    proc = subprocess.run([sys.executable, "-c", PROBE, json.dumps(list(argv)),
                           json.dumps(HEAVY)], capture_output=True, text=True, cwd=REPO,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_help_lists_the_groups_and_the_config_the_overrides_compose():
    proc = run_cli("emds_lab.cli", "--help", "task=fig1a", "seed=7")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "emds-lab -m [OVERRIDES...]" in out
    task_line = next(line for line in out.splitlines() if line.startswith("task: "))
    assert "fig1a" in task_line and "search_grasp" in task_line
    assert "_schema" not in task_line  # validation schemas are not options
    assert "hydra/launcher: local, ray_cluster, slurm, slurm_local" in out
    assert "name: fig1a" in out and "seed: 7" in out


def test_help_with_a_bad_override_is_a_config_error():
    proc = run_cli("emds_lab.cli", "--help", "task=nope")
    assert proc.returncode == 2
    assert "config error" in proc.stderr and "task/nope" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_help_and_config_errors_import_no_heavy_library():
    for argv, code in ((["--help"], 0), (["task=nope"], 2), (["seed=abc"], 2)):
        result = probe(*argv)
        assert result["code"] == code, (argv, result)
        assert result["heavy"] == [], (argv, result)


def test_a_run_still_imports_what_it_needs(tmp_path):
    result = probe("task=fig1a", "task.duration=0.05", "task.plot=false", "log.enabled=false",
                   f"hydra.run.dir={tmp_path}")
    assert result["code"] == 0
    assert "numpy" in result["heavy"] and "emds_lab.tasks.runner" in result["heavy"]


def test_no_shipped_config_sets_hydra_mode():
    """emds-lab takes the run mode from the flags alone (one composition fewer per start),
    which is what Hydra does only while no config sets ``hydra.mode``."""
    import yaml

    setting = []
    for path in sorted((REPO / "conf").rglob("*.yaml")):
        doc = yaml.safe_load(path.read_text()) or {}
        hydra_node = doc.get("hydra") if isinstance(doc, dict) else None
        if isinstance(hydra_node, dict) and "mode" in hydra_node:
            setting.append(path.name)
    assert setting == []


def test_hydras_mode_lookup_is_kept_when_the_mode_may_come_from_elsewhere():
    from hydra._internal.hydra import Hydra

    from emds_lab.cli.main import _mode_from_flags

    original = Hydra.get_mode
    with _mode_from_flags(["task=fig1a", "seed=3"]):
        assert Hydra.get_mode is not original
        assert Hydra.get_mode(None, "config", []) is None
    assert Hydra.get_mode is original
    for argv in (["hydra.mode=MULTIRUN"], ["--config-dir", "/elsewhere"], ["-cn", "other"],
                 ["hydra.searchpath=[file:///x]"]):
        with _mode_from_flags(argv):
            assert Hydra.get_mode is original, argv
