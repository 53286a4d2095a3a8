"""Importing emds_lab changes nothing in the process: no environment variable, global random
state, matplotlib backend, logging configuration or warnings filter of its own.

Each check runs in a fresh interpreter. The package's own modules are compared with what the
third-party modules they import do by themselves (scikit-learn, for one, sets
``KMP_DUPLICATE_LIB_OK`` and draws from :mod:`random` on import): the same third-party
modules, imported alone in the same order, must leave the same state.
"""

import json
import os
import subprocess
import sys

#: Standard library only below them: nothing of the process may change at all.
BARE = ["emds_lab", "emds_lab.numerics", "emds_lab.threads", "emds_lab.paths", "emds_lab.args",
        "emds_lab.cli", "emds_lab.cli.entry"]
PACKAGES = ["emds_lab.ds", "emds_lab.learning", "emds_lab.estimation", "emds_lab.signals",
            "emds_lab.sim", "emds_lab.log", "emds_lab.tasks", "emds_lab.tasks.runner",
            "emds_lab.experiments", "emds_lab.sweep", "emds_lab.cli", "emds_lab.cli.replay",
            "emds_lab.cli.report", "emds_lab.cli.results", "emds_lab.cli.bench"]

PROBE = r"""
import importlib, json, logging, os, random, sys, warnings
random.seed(1234)
names = json.loads(sys.argv[1])
if sys.argv[2] == "numpy":  # numpy's global generator starts from entropy: seed it first
    import numpy
    numpy.random.seed(1234)
before = set(sys.modules)
for name in names:
    importlib.import_module(name)
state = {"environ": dict(os.environ), "random": repr(random.getstate()),
         "root_logger": repr((logging.root.level, logging.root.handlers)),
         "emds_logger": repr((logging.getLogger("emds_lab").level,
                              logging.getLogger("emds_lab").handlers)),
         "warnings": repr(warnings.filters)}
if "numpy" in sys.modules:
    np = sys.modules["numpy"]
    state["numpy_random"] = repr(np.random.get_state(legacy=False))
if "matplotlib" in sys.modules:
    rc = sys.modules["matplotlib"].rcParams
    values = ((k, repr(dict.__getitem__(rc, k))) for k in rc)  # the backend left unresolved
    state["matplotlib"] = repr(sorted((k, v) for k, v in values if " at 0x" not in v))
imported = [m for m in sys.modules if m not in before]
print(json.dumps({"state": state, "imported": imported}))
"""


def _probe(names: list[str], env: dict, first: str = "") -> dict:
    proc = subprocess.run([sys.executable, "-c", PROBE, json.dumps(names), first],
                          capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout)


def _clean_env() -> dict:
    return {k: v for k, v in os.environ.items()
            if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES", "OMP_NUM_THREADS",
                         "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "MPLBACKEND")}


def test_importing_the_package_and_its_entry_points_changes_nothing():
    env = _clean_env()
    nothing = _probe([], env)
    got = _probe(BARE, env)
    assert got["state"] == nothing["state"]
    assert not [m for m in got["imported"] if m.split(".")[0] in ("numpy", "scipy", "hydra")]


def test_the_subpackages_change_nothing_their_dependencies_do_not():
    env = _clean_env()
    ours = _probe(PACKAGES, env, first="numpy")
    assert len(ours["imported"]) > 100
    third_party = [m for m in ours["imported"]
                   if m.split(".")[0] not in ("emds_lab", "hydra_plugins", "__main__")]
    theirs = _probe(third_party, env, first="numpy")
    for key, value in ours["state"].items():
        assert value == theirs["state"][key], key
    assert ours["state"]["environ"].keys() - env.keys() <= {"KMP_DUPLICATE_LIB_OK",
                                                             "KMP_INIT_AT_FORK"}
