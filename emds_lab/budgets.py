"""Fixed budgets of time and memory for every file emds_lab reads, and the checks that apply them.

A run log, an artifact or a sample file may come from anyone, so every reader bounds its work
*while* reading: a count or a size is compared with its budget before the bytes or objects it
declares are produced. Exceeding a budget raises :class:`BudgetError`, a ``ValueError`` whose
message is one line naming the file, the budget and the value (the command-line tools print
it and exit 2).

The defaults hold the project's own files with at least ten times headroom. Measured on the
log of a 30-s ``search_grasp`` trial (the default task; ``task=fig1a`` logs less), on the
artifacts of ``learn_od``, ``learn_gpmds`` and ``learn_hs``, on the arrays shipped in
``emds_lab/data`` and on the distance-field caches of the Exp. 1 objects:

=========================  =============  ==================================================
budget                     default        the project's own files use
=========================  =============  ==================================================
``LOG_FILE_BYTES``         1 GiB          869 KiB (a 30-s trial's ``run.mcap``)
``LOG_CHUNK_BYTES``        64 MiB         68 KiB (one chunk, uncompressed)
``LOG_TOTAL_BYTES``        256 MiB        3.0 MiB (a 30-s trial, all chunks)
``LOG_RECORDS``            100,000        391 top-level records
``LOG_RESYNC_TRIES``       100,000        none (only damage is resynced past)
``LOG_MESSAGES``           250,000        3,643 messages
``LOG_MESSAGE_BYTES``      16 MiB         4.8 KiB (one ``/scene`` update)
``SCHEMA_BYTES``           1 MiB          5.4 KiB (``foxglove.SceneUpdate``)
``SCHEMA_DEPTH``           50             5 nested message types
``SCHEMA_FIELDS``          500            14 fields in one message type
``SCHEMA_TYPES``           500            19 message types in one schema
``JSON_DEPTH``             64             5 levels (a GP-MDS artifact's JSON)
``JSON_BYTES``             64 MiB         6.1 KiB (a GP-MDS artifact's JSON)
``NPZ_MEMBERS``            256            20 arrays (``demos_curved_2d.npz``)
``NPZ_ARRAY_BYTES``        256 MiB        11.7 MiB (an array of a distance-field cache)
``NPZ_TOTAL_BYTES``        512 MiB        15.6 MiB (a distance-field cache)
=========================  =============  ==================================================
"""

from __future__ import annotations

import math
import re
import zipfile
import zlib
from collections.abc import Callable, Collection
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "BudgetError", "mib", "nests_deeper", "check_json_bytes", "read_npz",
    "LOG_FILE_BYTES", "LOG_CHUNK_BYTES", "LOG_TOTAL_BYTES", "LOG_RECORDS", "LOG_RESYNC_TRIES",
    "LOG_MESSAGES", "LOG_MESSAGE_BYTES",
    "SCHEMA_BYTES", "SCHEMA_DEPTH", "SCHEMA_FIELDS", "SCHEMA_TYPES",
    "JSON_DEPTH", "JSON_BYTES", "NPZ_MEMBERS", "NPZ_ARRAY_BYTES", "NPZ_TOTAL_BYTES",
]

#: Bytes of one MCAP file (it is read into memory whole).
LOG_FILE_BYTES = 2**30
#: Uncompressed bytes one MCAP chunk may declare (and be decompressed to).
LOG_CHUNK_BYTES = 64 * 2**20
#: Bytes decompressed from one log in all, counting chunks that fail their CRC and the
#: chunks tried while resyncing after damage.
LOG_TOTAL_BYTES = 256 * 2**20
#: Top-level records read from one log.
LOG_RECORDS = 100_000
#: Places tried while resyncing on the next valid record after damage, in one log.
LOG_RESYNC_TRIES = 100_000
#: Messages read from one log.
LOG_MESSAGES = 250_000
#: Bytes of one message.
LOG_MESSAGE_BYTES = 16 * 2**20
#: Bytes of one schema record.
SCHEMA_BYTES = 2**20
#: Nesting of message types in one protobuf schema (a type that contains itself is refused).
SCHEMA_DEPTH = 50
#: Fields of one protobuf message type.
SCHEMA_FIELDS = 500
#: Message types in one protobuf schema.
SCHEMA_TYPES = 500
#: Nesting of arrays and objects in one JSON document or message.
JSON_DEPTH = 64
#: Bytes of one JSON file.
JSON_BYTES = 64 * 2**20
#: Arrays in one ``.npz`` archive.
NPZ_MEMBERS = 256
#: Bytes one array of an ``.npz`` archive may declare.
NPZ_ARRAY_BYTES = 256 * 2**20
#: Bytes of all the arrays read from one ``.npz`` archive.
NPZ_TOTAL_BYTES = 512 * 2**20


class BudgetError(ValueError):
    """A file declares or holds more than a reading budget allows.

    Parameters
    ----------
    message : str
        One line: the file, what exceeded which budget, and by how much.
    """


def mib(n: int) -> str:
    """A byte budget for a message: ``64 MiB``, ``1 GiB`` or ``512 bytes``."""
    if n >= 2**30 and n % 2**30 == 0:
        return f"{n // 2**30} GiB"
    if n >= 2**20 and n % 2**20 == 0:
        return f"{n // 2**20} MiB"
    return f"{n} bytes"


_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"', re.DOTALL)
_BRACKETS = re.compile(rb"[\[\]{}]")


def nests_deeper(data: bytes, limit: int = JSON_DEPTH) -> bool:
    """Whether JSON text nests arrays and objects more than ``limit`` levels deep.

    A scan of the brackets outside strings, without parsing and without recursion, so that a
    document nested deeper than a parser's recursion is refused before it is parsed. Text
    with at most ``limit`` opening brackets is not scanned.

    Parameters
    ----------
    data : bytes
        JSON text (UTF-8).
    limit : int
        The depth allowed.
    """
    if data.count(b"[") + data.count(b"{") <= limit:
        return False
    depth = 0
    for match in _BRACKETS.finditer(_STRING.sub(b'""', data)):
        if match.group() in b"[{":
            depth += 1
            if depth > limit:
                return True
        else:
            depth -= 1
    return False


def check_json_bytes(data: bytes, what: str, depth: int = JSON_DEPTH) -> None:
    """Raise :class:`BudgetError` if JSON text nests deeper than ``depth``.

    Parameters
    ----------
    data : bytes
        The JSON text.
    what : str
        The file (and place in it) the text comes from, for the message.
    depth : int
        The depth budget.
    """
    if nests_deeper(data, depth):
        raise BudgetError(f"{what}: JSON nests more than {depth} levels deep, over the "
                          f"{depth}-level JSON depth budget")


def _file_error(message: str, file: Any = None, field: Any = None) -> Exception:
    return ValueError(message)


_PIECE = 2**20  # bytes of an array read at a time


def read_npz(path: str | Path,
             members: Collection[str] | Callable[[str], bool] | None = None,
             error: Callable[..., Exception] = _file_error) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` archive, read without pickle and within budgets.

    Only the arrays named in ``members`` (or those it accepts, when it is a function; every
    array when None) are read, at most :data:`NPZ_MEMBERS` of them. Before anything is
    allocated, each array's ``.npy`` header (shape, dtype) is parsed and the bytes it
    declares are checked against what the member holds in the archive and against
    :data:`NPZ_ARRAY_BYTES`, and their sum against :data:`NPZ_TOTAL_BYTES`; the data is
    then read in pieces of at most 1 MiB.

    Zero-byte, truncated or corrupt archives, a plain ``.npy`` file renamed ``.npz``, object
    arrays (which need pickle) and arrays over a budget all raise ``error(message, path[,
    array name])`` (a ``ValueError`` by default), the message naming the file and the array.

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
            if len(infos) > NPZ_MEMBERS:
                raise error(f"{path}: {len(infos)} arrays, over the {NPZ_MEMBERS}-array "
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
                 error: Callable[..., Exception]) -> np.ndarray:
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
    if max(nbytes, count) > NPZ_ARRAY_BYTES:
        raise error(f"{path}: array {name!r} declares shape {shape} of {dtype} ({nbytes} "
                    f"bytes), over the {mib(NPZ_ARRAY_BYTES)} array budget", path, name)
    if nbytes != held:
        raise error(f"{path}: array {name!r} declares shape {shape} of {dtype} ({nbytes} "
                    f"bytes), its member holds {held} bytes of data", path, name)
    if total + nbytes > NPZ_TOTAL_BYTES:
        raise error(f"{path}: arrays of more than {total + nbytes} bytes, over the "
                    f"{mib(NPZ_TOTAL_BYTES)} .npz budget", path, name)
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
