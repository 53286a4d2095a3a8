"""The wheel's packages: the code under ``emds_lab/`` and ``hydra_plugins/``, and the
top-level ``conf/`` as ``emds_lab.conf`` with every folder below it (``pyproject.toml`` maps
the folder and names its YAML as package data). The list is found here, so a new folder
ships without an edit."""

from pathlib import Path

from setuptools import find_namespace_packages, setup

ROOT = Path(__file__).resolve().parent
CONF = ["emds_lab.conf", *sorted(
    "emds_lab.conf." + ".".join(d.relative_to(ROOT / "conf").parts)
    for d in (ROOT / "conf").rglob("*") if d.is_dir())]

setup(packages=[*find_namespace_packages(where=str(ROOT), include=["emds_lab*", "hydra_plugins*"],
                                         exclude=["*.__pycache__"]), *CONF])
