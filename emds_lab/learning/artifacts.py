"""Learned-model artifacts: one JSON file plus one ``.npz`` file, no pickle.

An artifact named ``<prefix>`` is the pair

``<prefix>.json``
    ``{"format": "emds_lab.artifact", "version": 1, "kind": "<kind>",
    "params": {...}, "arrays": {"<name>": {"shape": [...], "dtype": "<str>"}},
    "npz": "<prefix file name>.npz"}``. ``params`` holds JSON values only
    (numbers, strings, booleans, null, lists, nested objects).
``<prefix>.npz``
    The arrays named in ``"arrays"``, written with :func:`numpy.savez` and read
    without pickle; only those arrays are read, within the budgets of
    :mod:`emds_lab.budgets` (as is the JSON file).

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

from .errors import DataError, read_json, read_npz

FORMAT = "emds_lab.artifact"
VERSION = 1

__all__ = [
    "ArtifactError",
    "save_artifact",
    "load_artifact",
    "artifact_paths",
    "nest_state",
    "unnest_state",
    "check_shape",
    "check_param",
]


class ArtifactError(DataError):
    """An artifact is missing, malformed, not of the expected kind, or fails validation."""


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
        return read_json(p).get("format") == FORMAT
    except (DataError, AttributeError):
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
        raise ArtifactError(f"artifact file {json_path} not found (expected <prefix>.json)",
                            json_path)
    doc = read_json(json_path, ArtifactError)
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ArtifactError(f"{json_path} is not an emds_lab artifact (no format={FORMAT!r})",
                            json_path, "format")
    if doc.get("version") != VERSION:
        raise ArtifactError(f"{json_path}: version {doc.get('version')!r}, expected {VERSION}",
                            json_path, "version")
    found = doc.get("kind")
    if not isinstance(found, str):
        raise ArtifactError(f"{json_path}: 'kind' is {found!r}, expected a model kind string",
                            json_path, "kind")
    if kind is not None and found != kind:
        raise ArtifactError(f"{json_path} holds a {found!r} model, expected {kind!r}",
                            json_path, "kind")
    params, specs = doc.get("params", {}), doc.get("arrays", {})
    if not isinstance(params, dict):
        raise ArtifactError(f"{json_path}: 'params' must be an object, got {params!r}",
                            json_path, "params")
    if not isinstance(specs, dict):
        raise ArtifactError(f"{json_path}: 'arrays' must be an object of name -> "
                            "{shape, dtype}", json_path, "arrays")
    npz_name = doc.get("npz", npz_path.name)
    if not isinstance(npz_name, str) or Path(npz_name).name != npz_name:
        raise ArtifactError(f"{json_path}: 'npz' must be a file name next to the JSON, got "
                            f"{npz_name!r}", json_path, "npz")
    npz_path = json_path.with_name(npz_name)
    if not npz_path.is_file():
        raise ArtifactError(f"array file {npz_path} of artifact {json_path} not found", npz_path)
    data = read_npz(npz_path, ArtifactError, members=specs)
    arrays = {}
    for name, spec in specs.items():
        field = f"arrays.{name}"
        if (not isinstance(spec, dict) or not isinstance(spec.get("shape"), list)
                or not all(isinstance(n, int) and n >= 0 for n in spec["shape"])
                or not isinstance(spec.get("dtype"), str)):
            raise ArtifactError(f"{json_path}: {field} must be {{'shape': [int, ...], "
                                f"'dtype': str}}, got {spec!r}", json_path, field)
        if name not in data:
            raise ArtifactError(f"array {name!r} listed in {json_path} is missing from {npz_path}",
                                npz_path, name)
        arr = data[name]
        if list(arr.shape) != spec["shape"] or arr.dtype.str != spec["dtype"]:
            raise ArtifactError(
                f"array {name!r} in {npz_path} has shape {arr.shape} dtype {arr.dtype.str}, "
                f"expected shape {tuple(spec['shape'])} dtype {spec['dtype']}", npz_path, name)
        if arr.dtype.kind not in "biuf":
            raise ArtifactError(f"array {name!r} in {npz_path} has dtype {arr.dtype}, expected "
                                "real numbers", npz_path, name)
        if not np.all(np.isfinite(arr)):
            raise ArtifactError(f"array {name!r} in {npz_path} holds NaN or inf, expected "
                                "finite values", npz_path, name)
        arrays[name] = arr
    return found, params, arrays


def check_shape(arrays: dict[str, np.ndarray], name: str, shape: tuple, where: str) -> np.ndarray:
    """``arrays[name]`` as float, checked against ``shape`` (None entries match any size)."""
    require(arrays, [name], where)
    arr = np.asarray(arrays[name], dtype=float)
    if arr.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, arr.shape)):
        want = tuple("n" if s is None else s for s in shape)
        raise ArtifactError(f"{where}: array {name!r} has shape {arr.shape}, expected {want}",
                            None, name)
    if not np.all(np.isfinite(arr)):
        raise ArtifactError(f"{where}: array {name!r} holds NaN or inf", None, name)
    return arr


def check_param(params: dict[str, Any], name: str, where: str, default: Any = None,
                positive: bool = True, allow_none: bool = False) -> Any:
    """A numeric parameter of an artifact, checked finite (and > 0 when ``positive``)."""
    value = params.get(name, default)
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ArtifactError(f"{where}: param {name!r} is {value!r}, expected a finite number",
                            None, name)
    if positive and not value > 0:
        raise ArtifactError(f"{where}: param {name!r} is {value!r}, expected > 0", None, name)
    return value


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
