"""CITATION.cff is valid Citation File Format 1.2.0 and cites the paper the README cites."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def _cff() -> dict:
    return yaml.safe_load((REPO / "CITATION.cff").read_text())


def test_citation_file_has_the_required_keys():
    cff = _cff()
    assert cff["cff-version"] == "1.2.0"
    for key in ("message", "title", "authors"):
        assert cff.get(key), f"CITATION.cff: {key} missing or empty"
    assert cff["type"] == "software"
    assert isinstance(cff["version"], str), "CITATION.cff: version must be a string"
    assert cff["license"] == "MIT"
    paper = cff["preferred-citation"]
    for key in ("type", "title", "authors", "year"):
        assert paper.get(key), f"CITATION.cff preferred-citation: {key} missing or empty"
    assert all(a.get("family-names") and a.get("given-names") for a in paper["authors"])


def test_the_preferred_citation_is_the_readme_s_citation():
    paper = _cff()["preferred-citation"]
    readme = (REPO / "README.md").read_text()
    quoted = re.search(r'^> (.+?), "(.+?)",\n> (.+?), (\d{4})\.$', readme, re.M)
    assert quoted, "README.md quotes no citation as '> AUTHORS, \"TITLE\",\\n> VENUE, YEAR.'"
    authors, title, venue, year = quoted.groups()
    assert title == paper["title"]
    assert int(year) == paper["year"]
    assert venue == paper["collection-title"]
    initials = [f"{a['given-names'][0]}. {a['family-names']}" for a in paper["authors"]]
    assert authors.split(", ") == initials
    bibtex = re.search(r"^```bibtex\n(.*?)^```", readme, re.S | re.M).group(1)
    assert f"title     = {{{title}}}" in bibtex and f"year      = {{{year}}}" in bibtex
    names = " and ".join(f"{a['family-names']}, {a['given-names']}" for a in paper["authors"])
    assert f"author    = {{{names}}}" in bibtex
