"""Learned-model artifacts: one JSON file plus one ``.npz`` file, no pickle.

An artifact named ``<prefix>`` is the pair

``<prefix>.json``
    ``{"format": "emds_lab.artifact", "version": 1, "kind": "<kind>",
    "params": {...}, "arrays": {"<name>": {"shape": [...], "dtype": "<str>"}},
    "npz": "<prefix file name>.npz"}``. ``params`` holds JSON values only
    (numbers, strings, booleans, null, lists, nested objects).
``<prefix>.npz``
    The arrays named in ``"arrays"``, written with :func:`numpy.savez` and read
    with ``allow_pickle=False``.

Arrays are stored bit-exactly, so a model rebuilt from its arrays (rather
than refitted) predicts bit-identically. Models nest other models (GP-MDS
holds its original dynamics) with :func:`nest_state` / :func:`unnest_state`:
the inner model's parameters go under one params key and its arrays get a
``"<key>."`` prefix.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = "emds_lab.artifact"
VERSION = 1

__all__ = [
    "ArtifactError",
    "save_artifact",
    "load_artifact",
    "artifact_paths",
    "nest_state",
    "unnest_state",
]


class ArtifactError(ValueError):
    """An artifact is missing, malformed, or not of the expected kind."""


def artifact_paths(path: str | Path, kind: str | None = None) -> tuple[Path, Path]:
    """Return the ``(json, npz)`` paths of an artifact.

    Parameters
    ----------
    path : str or Path
        A prefix (``runs/x/od``), either file of the pair (``od.json``,
        ``od.npz``), or a directory. For a directory, the artifact is
        ``<dir>/<kind>.json`` when ``kind`` is given, otherwise the only
        ``*.json`` artifact in it.
    kind : str, optional
        Model kind, used to name the files inside a directory.
    """
    path = Path(path)
    if path.is_dir():
        if kind is not None:
            prefix = path / kind
        else:
            candidates = sorted(p for p in path.glob("*.json") if _is_artifact_json(p))
            if len(candidates) != 1:
                raise ArtifactError(
                    f"directory {path} holds {len(candidates)} artifact JSON files "
                    f"({[p.name for p in candidates]}); pass the file or the prefix"
                )
            prefix = candidates[0].with_suffix("")
    elif path.suffix in (".json", ".npz"):
        prefix = path.with_suffix("")
    else:
        prefix = path
    return prefix.with_name(prefix.name + ".json"), prefix.with_name(prefix.name + ".npz")


def _is_artifact_json(p: Path) -> bool:
    try:
        return json.loads(p.read_text()).get("format") == FORMAT
    except (OSError, ValueError, AttributeError):
        return False


def save_artifact(
    path: str | Path, kind: str, params: dict[str, Any], arrays: dict[str, np.ndarray]
) -> Path:
    """Write an artifact and return the path of its JSON file.

    Parameters
    ----------
    path : str or Path
        Prefix or directory (see :func:`artifact_paths`); parent folders are
        created.
    kind : str
        Model kind (``"stable_linear_ds"``, ``"seds"``, ``"gp_mds"``, ...).
    params : dict
        JSON-serialisable hyper-parameters and scalars. Non-finite floats are
        rejected (JSON has no NaN).
    arrays : dict of str to ndarray
        Numeric arrays (object arrays are rejected).
    """
    json_path, npz_path = artifact_paths(path, kind)
    json_path.parent.mkdir(parents=True, exist_ok=True)
    _check_json(params, "params")
    meta = {}
    clean = {}
    for name, value in arrays.items():
        arr = np.asarray(value)
        if arr.dtype == object:
            raise ArtifactError(f"array {name!r} has dtype object; only numeric arrays are stored")
        clean[name] = arr
        meta[name] = {"shape": list(arr.shape), "dtype": arr.dtype.str}
    doc = {
        "format": FORMAT,
        "version": VERSION,
        "kind": kind,
        "params": params,
        "arrays": meta,
        "npz": npz_path.name,
    }
    with open(npz_path, "wb") as fh:
        np.savez(fh, **clean)
    json_path.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    return json_path


def load_artifact(
    path: str | Path, kind: str | None = None
) -> tuple[str, dict[str, Any], dict[str, np.ndarray]]:
    """Read an artifact written by :func:`save_artifact`.

    Parameters
    ----------
    path : str or Path
        Prefix, either file of the pair, or a directory.
    kind : str, optional
        Expected kind; a different kind raises :class:`ArtifactError`.

    Returns
    -------
    kind : str
    params : dict
    arrays : dict of str to ndarray
    """
    json_path, npz_path = artifact_paths(path, kind)
    if not json_path.is_file():
        raise ArtifactError(f"artifact file {json_path} not found (expected <prefix>.json)")
    try:
        doc = json.loads(json_path.read_text())
    except ValueError as exc:
        raise ArtifactError(f"artifact file {json_path} is not valid JSON: {exc}") from exc
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ArtifactError(f"{json_path} is not an emds_lab artifact (no format={FORMAT!r})")
    if doc.get("version") != VERSION:
        raise ArtifactError(f"{json_path}: version {doc.get('version')!r}, expected {VERSION}")
    found = doc.get("kind")
    if kind is not None and found != kind:
        raise ArtifactError(f"{json_path} holds a {found!r} model, expected {kind!r}")
    npz_path = json_path.with_name(doc.get("npz", npz_path.name))
    if not npz_path.is_file():
        raise ArtifactError(f"array file {npz_path} of artifact {json_path} not found")
    arrays = {}
    with np.load(npz_path, allow_pickle=False) as data:
        for name, spec in doc.get("arrays", {}).items():
            if name not in data.files:
                raise ArtifactError(
                    f"array {name!r} listed in {json_path} is missing from {npz_path}"
                )
            arr = data[name]
            if list(arr.shape) != spec["shape"] or arr.dtype.str != spec["dtype"]:
                raise ArtifactError(
                    f"array {name!r} in {npz_path} has shape {arr.shape} dtype {arr.dtype.str}, "
                    f"expected shape {tuple(spec['shape'])} dtype {spec['dtype']}"
                )
            arrays[name] = arr
    return found, doc.get("params", {}), arrays


def require(arrays: dict[str, np.ndarray], names: list[str], where: str) -> None:
    """Raise :class:`ArtifactError` naming the first array of ``names`` not in ``arrays``."""
    for name in names:
        if name not in arrays:
            raise ArtifactError(f"{where}: array {name!r} missing (have {sorted(arrays)})")


def nest_state(
    key: str,
    inner: tuple[str, dict[str, Any], dict[str, np.ndarray]],
    params: dict[str, Any],
    arrays: dict[str, np.ndarray],
) -> None:
    """Store an inner model state ``(kind, params, arrays)`` under ``key`` (in place)."""
    kind, p, a = inner
    params[key] = {"kind": kind, "params": p}
    for name, value in a.items():
        arrays[f"{key}.{name}"] = value


def unnest_state(
    key: str, params: dict[str, Any], arrays: dict[str, np.ndarray]
) -> tuple[str, dict[str, Any], dict[str, np.ndarray]]:
    """Inverse of :func:`nest_state`: return the inner ``(kind, params, arrays)``."""
    if key not in params or not isinstance(params[key], dict) or "kind" not in params[key]:
        raise ArtifactError(f"nested model {key!r} missing from artifact params")
    prefix = key + "."
    inner = {n[len(prefix) :]: v for n, v in arrays.items() if n.startswith(prefix)}
    return params[key]["kind"], params[key].get("params", {}), inner


def _check_json(value: Any, where: str) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            if not isinstance(k, str):
                raise ArtifactError(f"{where}: key {k!r} is not a string")
            _check_json(v, f"{where}.{k}")
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _check_json(v, f"{where}[{i}]")
    elif isinstance(value, float):
        if not math.isfinite(value):
            raise ArtifactError(f"{where} = {value}: JSON cannot hold non-finite floats")
    elif value is None or isinstance(value, (bool, int, str)):
        pass
    else:
        raise ArtifactError(
            f"{where} has type {type(value).__name__}; params must be JSON values "
            "(put arrays in the arrays dict)"
        )
