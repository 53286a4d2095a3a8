"""The learning layer's bad-input error, and the ``.npz`` and JSON readers every loader uses
(pickle-free, within the budgets of :mod:`emds_lab.budgets`).

:class:`DataError` is raised for any damaged or malformed file the learning layer reads
(demonstrations, teacher samples, artifacts). It is a ``ValueError``; its message is one line
naming the file, the field and what was expected, and the attributes ``file`` and ``field``
carry the same for callers (the CLI maps it to exit 2).
"""

from __future__ import annotations

import json
import math
import zipfile
import zlib
from collections.abc import Callable, Collection
from pathlib import Path
from typing import Any

import numpy as np

from emds_lab import budgets
from emds_lab.budgets import mib, nests_deeper

__all__ = ["DataError", "read_npz", "read_json", "check_finite_array"]

_PIECE = 2**20  # bytes read at a time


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

    Only the arrays named in ``members`` (or those it accepts, when it is a function; every
    array when None) are read, at most :data:`~emds_lab.budgets.NPZ_MEMBERS` of them. Before
    anything is allocated, each array's ``.npy`` header (shape, dtype) is parsed and the
    bytes it declares are checked against what the member holds in the archive and against
    :data:`~emds_lab.budgets.NPZ_ARRAY_BYTES`, and their sum against
    :data:`~emds_lab.budgets.NPZ_TOTAL_BYTES`; the data is then read in bounded pieces.

    Zero-byte, truncated or corrupt archives, a plain ``.npy`` file renamed ``.npz``, object
    arrays (which need pickle) and arrays over a budget all raise ``error`` naming the file
    (and the array).

    Returns
    -------
    arrays : dict of str to ndarray
        By name (the member name without ``.npy``).
    """
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise error(f"{path}: cannot be read ({exc.strerror or exc})", path) from exc
    if size == 0:
        raise error(f"{path}: empty file (0 bytes), expected an .npz archive", path)
    wanted = members if callable(members) or members is None else set(members).__contains__
    try:
        with zipfile.ZipFile(path) as archive:
            infos = [i for i in archive.infolist() if i.filename.endswith(".npy")
                     and (wanted is None or wanted(i.filename[:-4]))]
            if len(infos) > budgets.NPZ_MEMBERS:
                raise error(f"{path}: {len(infos)} arrays, over the {budgets.NPZ_MEMBERS}-array "
                            ".npz budget", path)
            out, total = {}, 0
            for info in infos:
                name = info.filename[:-4]
                with archive.open(info) as fh:
                    out[name] = _read_member(path, name, info, fh, total, error)
                total += out[name].nbytes
    except zipfile.BadZipFile as exc:
        if _is_npy(path):
            raise error(f"{path}: holds a single .npy array, expected an .npz archive of "
                        "named arrays (np.savez)", path) from None
        raise error(f"{path}: not a readable .npz archive ({exc})", path) from exc
    except (OSError, EOFError, zlib.error, NotImplementedError, RuntimeError) as exc:
        raise error(f"{path}: not a readable .npz archive ({exc})", path) from exc
    return out


def _is_npy(path: Path) -> bool:
    with path.open("rb") as fh:
        return fh.read(6) == b"\x93NUMPY"


def _read_member(path: Path, name: str, info: zipfile.ZipInfo, fh: Any, total: int,
                 error: type[DataError]) -> np.ndarray:
    """One array of an archive: header parsed and checked, then the data in pieces."""
    fmt = np.lib.format
    try:
        version = fmt.read_magic(fh)
        header = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
        shape, fortran, dtype = header(fh)
    except (ValueError, EOFError, OSError, zlib.error, zipfile.BadZipFile) as exc:
        raise error(f"{path}: array {name!r} has no readable .npy header ({exc})",
                    path, name) from None
    if dtype.hasobject:
        raise error(f"{path}: array {name!r} has dtype {dtype}, which needs pickle to read; "
                    "expected a numeric array", path, name)
    count = math.prod(shape)
    nbytes = count * dtype.itemsize
    held = info.file_size - fh.tell()
    if max(nbytes, count) > budgets.NPZ_ARRAY_BYTES:
        raise error(f"{path}: array {name!r} declares shape {shape} of {dtype} ({nbytes} "
                    f"bytes), over the {mib(budgets.NPZ_ARRAY_BYTES)} array budget", path, name)
    if nbytes != held:
        raise error(f"{path}: array {name!r} declares shape {shape} of {dtype} ({nbytes} "
                    f"bytes), its member holds {held} bytes of data", path, name)
    if total + nbytes > budgets.NPZ_TOTAL_BYTES:
        raise error(f"{path}: arrays of more than {total + nbytes} bytes, over the "
                    f"{mib(budgets.NPZ_TOTAL_BYTES)} .npz budget", path, name)
    data = bytearray(nbytes)
    view, pos = memoryview(data), 0
    try:
        while pos < nbytes:
            n = fh.readinto(view[pos:pos + _PIECE])
            if not n:
                break
            pos += n
        fh.read(1)  # at the member's end: the zip checks its CRC
    except (OSError, EOFError, zlib.error, zipfile.BadZipFile) as exc:
        raise error(f"{path}: array {name!r} is truncated or corrupt ({exc})",
                    path, name) from None
    if pos != nbytes:
        raise error(f"{path}: array {name!r} is truncated ({pos} of {nbytes} bytes)",
                    path, name)
    return np.frombuffer(data, dtype=dtype).reshape(shape, order="F" if fortran else "C")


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
