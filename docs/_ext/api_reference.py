"""Sphinx extension: the API reference, one page per public package, from the docstrings.

At build time each package of :data:`PACKAGES` gets ``reference/api/<name>.md``: the
package's own docstring, then every public module under it (``automodule`` with its
members), found by walking the package, so a module added or removed needs no edit here.
Every member is documented once, in the module that defines it (``ignore-module-all`` in
``docs/conf.py``: a package's ``__all__`` re-exports are not listed again).
A name starting with ``_`` is private and left out. Members that emds_lab does not define
(imported from numpy, scikit-learn, ...) and scikit-learn's generated ``set_*_request``
methods are skipped (:func:`skip_member`).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from pathlib import Path
from typing import Any

#: (page, title, packages or modules documented on it, in order).
PACKAGES: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("ds", "The model", ("emds_lab.ds",)),
    ("learning", "Learning", ("emds_lab.learning",)),
    ("estimation", "Estimation", ("emds_lab.estimation",)),
    ("signals", "Signals", ("emds_lab.signals",)),
    ("sim", "Simulation", ("emds_lab.sim",)),
    ("log", "Run logs", ("emds_lab.log",)),
    ("tasks", "Tasks", ("emds_lab.tasks",)),
    ("replay", "Replay", ("emds_lab.replay",)),
    ("sweep", "Sweeps", ("emds_lab.sweep",)),
    ("exp1", "Experiment 1", ("emds_lab.experiments.exp1",)),
    ("exp2", "Experiment 2", ("emds_lab.experiments.exp2",)),
    ("core", "Budgets and numerics", ("emds_lab.budgets", "emds_lab.numerics")),
)
SKLEARN_REQUEST = re.compile(r"^set_\w+_request$")


def modules(name: str) -> list[str]:
    """``name`` and, for a package, every public module below it, depth first."""
    out = [name]
    mod = importlib.import_module(name)
    for info in pkgutil.iter_modules(getattr(mod, "__path__", [])):
        if not info.name.startswith("_"):
            out += modules(f"{name}.{info.name}")
    return out


def render(title: str, names: tuple[str, ...]) -> str:
    heading = ", ".join(f"`{n}`" for n in names)
    lines = [f"# {title}: {heading}", "", "```{eval-rst}"]
    for top in names:
        for name in modules(top):
            lines += [f".. automodule:: {name}", ""]
    lines[-1] = "```"
    return "\n".join(lines) + "\n"


def skip_member(app: Any, what: str, name: str, obj: Any, skip: bool, options: Any) -> bool | None:
    """Skip scikit-learn's metadata-routing setters and what emds_lab does not define."""
    if SKLEARN_REQUEST.match(name):
        return True
    module = getattr(obj, "__module__", None)
    if (inspect.isclass(obj) or inspect.isroutine(obj)) and isinstance(module, str) \
            and not module.startswith("emds_lab"):
        return True
    return None


def _generate(app: Any) -> None:
    folder = Path(app.srcdir) / "reference" / "api"
    folder.mkdir(parents=True, exist_ok=True)
    for page, title, names in PACKAGES:
        target = folder / f"{page}.md"
        text = render(title, names)
        if not target.is_file() or target.read_text() != text:
            target.write_text(text)


def setup(app: Any) -> dict:
    app.connect("builder-inited", _generate)
    app.connect("autodoc-skip-member", skip_member)
    return {"parallel_read_safe": True, "version": "1.0"}
