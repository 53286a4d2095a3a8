"""The documentation site builds with warnings as errors (``pip install -e '.[docs]'``)."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NEEDED = ("sphinx", "myst_parser", "furo")


@pytest.mark.slow
def test_the_docs_build_with_warnings_as_errors(tmp_path):
    missing = [m for m in NEEDED if importlib.util.find_spec(m) is None]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed (pip install -e '.[docs]')")
    out = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
         "-d", str(tmp_path / "doctrees"), str(ROOT / "docs"), str(tmp_path / "html")],
        capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr[-4000:]
    api = (tmp_path / "html" / "reference" / "api" / "ds.html").read_text()
    # generated from the docstrings: a class of emds_lab.ds with its numpydoc sections
    assert 'id="emds_lab.ds.emds.EMDS"' in api and "Parameters" in api
    learning = (tmp_path / "html" / "reference" / "api" / "learning.html").read_text()
    assert "set_fit_request" not in learning  # scikit-learn's generated setters are skipped


def _api_reference():
    spec = importlib.util.spec_from_file_location(
        "api_reference", ROOT / "docs" / "_ext" / "api_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_api_reference_lists_every_public_module_and_only_emds_labs_members():
    import numpy as np

    from emds_lab.learning.seds import SEDS

    api = _api_reference()
    ds = api.modules("emds_lab.ds")
    assert ds[0] == "emds_lab.ds" and "emds_lab.ds.emds" in ds
    assert not [m for m in ds if m.rsplit(".", 1)[1].startswith("_")]  # _arrays is private
    assert "emds_lab.learning.gpmds.guard" in api.modules("emds_lab.learning")
    page = api.render("The model", ("emds_lab.ds",))
    assert ".. automodule:: emds_lab.ds.activation\n" in page and page.endswith("```\n")
    # scikit-learn's generated setter on a class of emds_lab, and numpy's function: skipped
    assert "set_fit_request" in vars(SEDS)
    assert api.skip_member(None, "method", "set_fit_request", SEDS.set_fit_request, False, None)
    assert api.skip_member(None, "function", "asarray", np.asarray, False, None)
    assert api.skip_member(None, "class", "SEDS", SEDS, False, None) is None
