"""The seed-range registry (``docs/results/registry.json``): every seed range or data draw a
shipped figure reports, with every code state its trials ran on.

A range is *held out* only when each of its seeds was reported from one code state, the one
its page names: a seed run again on other code (even to check a change) has been seen by
the development that followed. ``emds-lab-results`` consults the registry for the role it
prints (:func:`role`) and records each section it writes (:func:`record`);
``tests/test_pages.py`` checks every page that calls a range held out against it.

The file holds ``{"about": TEXT, "ranges": [RANGE, ...]}``; a range is ``{"study": NAME,
"seeds": "START:STOP", "runs": [RUN, ...]}`` and a run ``{"code": COMMIT, "seeds":
"START:STOP", "kind": "reported" | "replay", "files": [PATH, ...]}`` (optionally
``shipped_in``, the commits that shipped its figures, and a ``note``). A ``replay`` reran
reported trials and found every outcome equal; it is listed, but its outcomes are not new.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .study import Seeds

#: The registry's place under the documentation folder.
REGISTRY = Path("results") / "registry.json"
HELD_OUT = "held out"
DEVELOPMENT = "development"
#: Seeds below this are development seeds whatever the registry says.
FIRST_HELD_OUT_SEED = 1000


class RegistryError(ValueError):
    """The registry file is not the JSON document the module docstring describes."""


def load(path: Path) -> dict[str, Any]:
    """The registry at ``path`` (an empty one when the file does not exist)."""
    if not path.is_file():
        return {"ranges": []}
    try:
        doc = json.loads(path.read_text())
        for rng in doc["ranges"]:
            Seeds.parse(rng["seeds"])
            for run in rng["runs"]:
                Seeds.parse(run["seeds"])
                if run["kind"] not in ("reported", "replay") or not run["code"]:
                    raise ValueError(f"run {run!r}: expected kind reported or replay, a code")
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise RegistryError(f"{path}: not a seed-range registry ({err})") from None
    return doc


def _overlaps(a: Seeds, b: Seeds) -> bool:
    return a.start < b.stop and b.start < a.stop


def code_states(doc: dict[str, Any], study: str, seeds: Seeds) -> list[str]:
    """The distinct code states ``study``'s reported runs over any seed of ``seeds`` ran on,
    in the order the registry lists them."""
    out: list[str] = []
    for rng in doc["ranges"]:
        if rng["study"] != study:
            continue
        for run in rng["runs"]:
            if (run["kind"] == "reported" and _overlaps(Seeds.parse(run["seeds"]), seeds)
                    and run["code"] not in out):
                out.append(run["code"])
    return out


def held_out_problem(doc: dict[str, Any], study: str, seeds: Seeds, code: str) -> str | None:
    """Why ``study`` on ``seeds`` from ``code`` is not held out, or None when it is: every
    seed run by reported runs of ``code`` alone."""
    if seeds.start < FIRST_HELD_OUT_SEED:
        return f"{study} {seeds}: seeds below {FIRST_HELD_OUT_SEED} are development seeds"
    codes = code_states(doc, study, seeds)
    if codes != [code]:
        return (f"{study} {seeds}: reported from {', '.join(codes) or 'no code state'} in the "
                f"registry; held out needs exactly one, {code}")
    covered = set()
    for rng in doc["ranges"]:
        for run in rng["runs"] if rng["study"] == study else []:
            if run["kind"] == "reported" and run["code"] == code:
                r = Seeds.parse(run["seeds"])
                covered.update(range(r.start, r.stop))
    missing = sorted(set(range(seeds.start, seeds.stop)) - covered)
    if missing:
        return f"{study} {seeds}: seeds {missing[0]}... not in the registry"
    return None


def role(doc: dict[str, Any], study: str, seeds: Seeds, codes: list[str]) -> str:
    """``held out`` when ``study``'s trials on ``seeds`` ran on one code state (``codes``:
    those of the sweeps that hold them) and the registry reports no seed of ``seeds`` from
    another (seeds from :data:`FIRST_HELD_OUT_SEED` on), else ``development``."""
    if seeds.start < FIRST_HELD_OUT_SEED or len(set(codes)) != 1:
        return DEVELOPMENT
    return HELD_OUT if set(code_states(doc, study, seeds)) <= set(codes) else DEVELOPMENT


def record(path: Path, study: str, seeds: Seeds, code: str, files: list[str]) -> bool:
    """Add a reported run of ``study`` on ``seeds`` from ``code`` to the registry at
    ``path``; returns False when the registry already lists it."""
    doc = load(path)
    run = {"code": code, "seeds": str(seeds), "kind": "reported", "files": files}
    for rng in doc["ranges"]:
        if rng["study"] == study and rng["seeds"] == str(seeds):
            if any(r["code"] == code and r["seeds"] == str(seeds) for r in rng["runs"]):
                return False
            rng["runs"].append(run)
            break
    else:
        doc["ranges"].append({"study": study, "seeds": str(seeds), "runs": [run]})
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1) + "\n")
    return True
