"""The paper's experiments, one package per experiment (task, teacher, plots, schemas).

Importing this package imports every experiment package in it, and each registers its
config schemas (``emds_lab.tasks.schemas.register``) when imported: a new experiment is
one new folder here. The generic ``emds_lab.tasks`` never imports this package; the CLIs
(``emds-lab``, ``emds-lab-replay``, the benchmarks) import it at start, and so must a
script that composes the shipped configs through Hydra's API.
The Fig. 1 examples need no code of their own (``conf/task/fig1*.yaml`` configure the
generic :class:`emds_lab.tasks.rollout.RolloutTask`).
"""

from __future__ import annotations

import importlib
import pkgutil

#: the experiment packages found here, by name (``exp1``, ``exp2``, ...)
EXPERIMENTS: tuple[str, ...] = tuple(
    sorted(m.name for m in pkgutil.iter_modules(__path__) if m.ispkg)
)

for _name in EXPERIMENTS:
    importlib.import_module(f"{__name__}.{_name}")
