"""Sphinx configuration of the emds_lab documentation (``pip install -e '.[docs]'``, then
``sphinx-build -W -b html docs docs/_build/html``)."""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

project = "emds_lab"
author = "emds_lab developers"
copyright = "2026, emds_lab developers"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "config_reference",
    "api_reference",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "results/*.md", "bench", "findings", "templates",
                    "Thumbs.db", ".DS_Store"]

myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# each member once, where it is defined (a package's __all__ re-exports are not repeated)
autodoc_default_options = {"members": True, "ignore-module-all": True, "show-inheritance": True,
                           "member-order": "bysource"}
autodoc_typehints = "description"
autodoc_mock_imports: list[str] = []
autosummary_generate = False
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_rtype = False
# an "Attributes" section as fields of its class, not a second description of each attribute
napoleon_use_ivar = True

html_theme = "furo"
html_title = "emds_lab"
html_static_path: list[str] = []
# Python objects that docstrings name but that are not documented here
nitpicky = False
# a short name in a docstring (a parameter's type ``path``, :mod:`guard`) that several
# objects carry resolves to one of them; that is not an error of the page
suppress_warnings = ["ref.python"]
