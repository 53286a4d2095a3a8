"""The learning layer's bad-input error, and the ``.npz`` and JSON readers every loader uses
(pickle-free, within the budgets of :mod:`emds_lab.budgets`).

:class:`DataError` is raised for any damaged or malformed file the learning layer reads
(demonstrations, teacher samples, artifacts). It is a ``ValueError``; its message is one line
naming the file, the field and what was expected, and the attributes ``file`` and ``field``
carry the same for callers (the CLI maps it to exit 2).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Collection
from pathlib import Path
from typing import Any

import numpy as np

from emds_lab import budgets
from emds_lab.budgets import mib, nests_deeper

__all__ = ["DataError", "read_npz", "read_json", "check_finite_array"]


class DataError(ValueError):
    """A data file (or an array read from one) does not have the documented form.

    Parameters
    ----------
    message : str
        One line, naming the file, the field and what was expected.
    file, field : str, optional
        The file and the array / column / key concerned.
    """

    def __init__(self, message: str, file: str | Path | None = None,
                 field: str | None = None) -> None:
        super().__init__(message)
        self.file = None if file is None else str(file)
        self.field = field


def read_json(path: str | Path, error: type[DataError] = DataError) -> Any:
    """A JSON file, its size (from ``stat``) and its nesting depth checked against the budgets
    of :mod:`emds_lab.budgets` before it is parsed.

    Raises ``error`` naming the file if it is unreadable, not UTF-8 JSON or over a budget.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > budgets.JSON_BYTES:
            raise error(f"{path}: {size} bytes, over the {mib(budgets.JSON_BYTES)} JSON file "
                        "budget", path)
        data = path.read_bytes()
    except OSError as exc:
        raise error(f"{path}: cannot be read ({exc.strerror or exc})", path) from exc
    if nests_deeper(data, budgets.JSON_DEPTH):
        raise error(f"{path}: JSON nests more than {budgets.JSON_DEPTH} levels deep, over the "
                    f"{budgets.JSON_DEPTH}-level JSON depth budget", path)
    try:
        return json.loads(data.decode("utf-8"))
    except (ValueError, RecursionError) as exc:  # UnicodeDecodeError is a ValueError
        raise error(f"{path}: not valid JSON ({exc})", path) from exc


def read_npz(path: str | Path, error: type[DataError] = DataError,
             members: Collection[str] | Callable[[str], bool] | None = None,
             ) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` archive, read without pickle and within budgets.

    :func:`emds_lab.budgets.read_npz`, raising ``error`` (a :class:`DataError`) naming the
    file and the array.
    """
    return budgets.read_npz(path, members, error)


def check_finite_array(arr: np.ndarray, where: str, name: str,
                       error: type[DataError] = DataError) -> np.ndarray:
    """``arr`` as a real float array; complex, non-numeric or non-finite values raise."""
    arr = np.asarray(arr)
    if np.iscomplexobj(arr):
        raise error(f"{where}: {name!r} holds complex values, expected real numbers", where, name)
    if arr.dtype.kind not in "biuf":
        raise error(f"{where}: {name!r} has dtype {arr.dtype}, expected real numbers",
                    where, name)
    arr = arr.astype(float)
    if not np.all(np.isfinite(arr)):
        idx = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise error(f"{where}: {name!r} has a non-finite value (NaN or inf) at index {idx}",
                    where, name)
    return arr
