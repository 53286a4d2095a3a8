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
