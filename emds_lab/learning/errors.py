"""The learning layer's bad-input error and the pickle-free ``.npz`` reader every loader uses.

:class:`DataError` is raised for any damaged or malformed file the learning layer reads
(demonstrations, teacher samples, artifacts). It is a ``ValueError``; its message is one line
naming the file, the field and what was expected, and the attributes ``file`` and ``field``
carry the same for callers (the CLI maps it to exit 2).
"""

from __future__ import annotations

import zipfile
import zlib
from pathlib import Path

import numpy as np

__all__ = ["DataError", "read_npz", "check_finite_array"]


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


def read_npz(path: str | Path, error: type[DataError] = DataError) -> dict[str, np.ndarray]:
    """Every array of an ``.npz`` archive, read without pickle.

    Zero-byte, truncated or corrupt archives, a plain ``.npy`` file renamed ``.npz`` and
    object arrays (which need pickle) all raise ``error`` naming the file (and the array).
    """
    path = Path(path)
    if path.stat().st_size == 0:
        raise error(f"{path}: empty file (0 bytes), expected an .npz archive", path)
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise error(f"{path}: not a readable .npz archive ({exc})", path) from exc
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise error(f"{path}: holds a single .npy array, expected an .npz archive of named "
                    "arrays (np.savez)", path)
    out = {}
    with data:
        for name in data.files:
            try:
                out[name] = data[name]
            except ValueError as exc:  # object arrays need pickle: refused
                raise error(f"{path}: array {name!r} cannot be read without pickle ({exc})",
                            path, name) from exc
            except (OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
                raise error(f"{path}: array {name!r} is truncated or corrupt ({exc})",
                            path, name) from exc
    return out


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
