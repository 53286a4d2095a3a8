"""Demonstrations: the data every learner in :mod:`emds_lab.learning` is fitted on.

A demonstration is one recorded motion: times ``t`` (T,), positions ``pos``
(T, d), optionally velocities ``vel`` (T, d) and an external signal ``s``
(T, m) recorded alongside (needed to learn h_s from velocities, eq. 6).

File formats (read without pickle)
----------------------------------
``.npz`` (NumPy archive)
    One demonstration: arrays ``t`` (T,), ``pos`` (T, d), optional ``vel``
    (T, d), optional ``s`` (T,) or (T, m).
    Several demonstrations: the same arrays suffixed ``_0``, ``_1``, ...
    (``t_0``, ``pos_0``, ``vel_0``, ``t_1``, ``pos_1``, ...); the indices must
    run from 0 without gaps. The two layouts cannot be mixed in one file.
``.csv`` (comma separated, one header line, ``#`` comment lines allowed)
    Columns ``t, x0, ..., x{d-1}``, optional ``v0, ..., v{d-1}``, optional
    ``s0, ..., s{m-1}``, optional ``demo`` (an integer id per row: rows with
    the same id form one demonstration, in order of first appearance).
A folder
    Every ``*.npz`` and ``*.csv`` file in it, in sorted name order.

Validation
----------
Every demonstration is checked when it is built: 1-D ``t`` strictly
increasing; ``pos`` 2-D with one row per time; ``vel`` and ``s`` with one row
per time (``vel`` also with d columns); all values finite; at least
``min_points`` (default 10) points; all demonstrations of a set with the same
d (and the same m). Errors name the file, the array or column and what was
expected.

Velocities when absent
----------------------
:func:`estimate_velocities`: at each time, the derivative of a least-squares
quadratic in t fitted over a centred window of ``window`` points (default 7;
shifted inwards at the ends). On a uniform grid this is the Savitzky-Golay
derivative filter; it also handles non-uniform grids. The fit limits the noise
amplification of plain finite differences.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from .errors import DataError, check_finite_array, read_npz

__all__ = [
    "Demonstration",
    "DemonstrationError",
    "load_demonstrations",
    "save_demonstrations",
    "stack_demonstrations",
    "estimate_velocities",
    "validate_demonstrations",
]

MIN_POINTS = 10


class DemonstrationError(DataError):
    """A demonstration file or array does not have the documented form."""


@dataclass(frozen=True)
class Demonstration:
    """One recorded motion.

    Attributes
    ----------
    t : array, shape (T,)
        Strictly increasing times in seconds.
    pos : array, shape (T, d)
    vel : array, shape (T, d) or None
        Velocities; None until :func:`estimate_velocities` fills them.
    s : array, shape (T, m) or None
        External signal recorded with the motion.
    source : str
        Where it came from (file name and index), used in error messages.
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray | None = None
    s: np.ndarray | None = None
    source: str = "<array>"

    @property
    def dim(self) -> int:
        """State dimension d."""
        return int(self.pos.shape[1])

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @classmethod
    def from_arrays(
        cls,
        t: np.ndarray,
        pos: np.ndarray,
        vel: np.ndarray | None = None,
        s: np.ndarray | None = None,
        source: str = "<array>",
        min_points: int = MIN_POINTS,
    ) -> "Demonstration":
        """Validate and build a demonstration (see the module docstring for the checks)."""
        t = _as_float(t, "t", source)
        pos = _as_float(pos, "pos", source)
        if t.ndim != 1:
            raise DemonstrationError(f"{source}: 't' has shape {t.shape}, expected (T,)")
        if pos.ndim != 2 or pos.shape[0] != t.shape[0] or pos.shape[1] < 1:
            raise DemonstrationError(
                f"{source}: 'pos' has shape {pos.shape}, expected (T, d) with T = {t.shape[0]} "
                "(one row per time)"
            )
        if t.shape[0] < min_points:
            raise DemonstrationError(
                f"{source}: {t.shape[0]} points, at least {min_points} are needed"
            )
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            i = int(bad[0])
            raise DemonstrationError(
                f"{source}: 't' must be strictly increasing; t[{i}] = {t[i]} and "
                f"t[{i + 1}] = {t[i + 1]}"
            )
        if vel is not None:
            vel = _as_float(vel, "vel", source)
            if vel.shape != pos.shape:
                raise DemonstrationError(
                    f"{source}: 'vel' has shape {vel.shape}, expected {pos.shape} like 'pos'"
                )
        if s is not None:
            s = _as_float(s, "s", source)
            if s.ndim == 1:
                s = s[:, None]
            if s.ndim != 2 or s.shape[0] != t.shape[0]:
                raise DemonstrationError(
                    f"{source}: 's' has shape {s.shape}, expected (T,) or (T, m) with T = "
                    f"{t.shape[0]}"
                )
        extent = float(np.max(np.ptp(pos, axis=0)))
        if not extent > 1e-12 * max(1.0, float(np.max(np.abs(pos)))):
            raise DemonstrationError(
                f"{source}: 'pos' is motionless (every row equal), expected a motion", source,
                "pos")
        return cls(t=t, pos=pos, vel=vel, s=s, source=source)


def _as_float(a: np.ndarray, name: str, source: str) -> np.ndarray:
    try:
        arr = np.asarray(a)
    except (TypeError, ValueError) as exc:
        raise DemonstrationError(f"{source}: {name!r} is not numeric ({exc})", source,
                                 name) from exc
    if arr.dtype.kind == "b" and name != "s":  # a signal may be on/off; times, positions not
        raise DemonstrationError(f"{source}: {name!r} holds booleans, expected real numbers",
                                 source, name)
    return check_finite_array(arr, source, name, DemonstrationError)


def estimate_velocities(demo: Demonstration, window: int = 7) -> Demonstration:
    """Return ``demo`` with ``vel`` filled by smoothed differences (kept if present).

    Parameters
    ----------
    demo : Demonstration
    window : int
        Odd number of points of the smoothing window (clipped to the
        demonstration length); see :func:`local_quadratic_derivative`.
    """
    if demo.vel is not None:
        return demo
    n = len(demo)
    w = min(int(window), n if n % 2 else n - 1)
    if w % 2 == 0:
        w -= 1
    vel = local_quadratic_derivative(demo.t, demo.pos, w)
    return replace(demo, vel=vel)


def local_quadratic_derivative(t: np.ndarray, pos: np.ndarray, window: int) -> np.ndarray:
    """Derivative of a least-squares quadratic fitted over ``window`` points around each time.

    The window is centred, and shifted inwards at the ends so it always holds ``window``
    points. On a uniform grid this is the Savitzky-Golay derivative filter; it is valid on
    non-uniform grids too. ``window < 3`` falls back to ``numpy.gradient``.

    Parameters
    ----------
    t : array, shape (T,)
    pos : array, shape (T, d)
    window : int

    Returns
    -------
    vel : array, shape (T, d)
    """
    n = t.shape[0]
    if window < 3 or n < 3:
        return np.gradient(pos, t, axis=0)
    half = window // 2
    start = np.clip(np.arange(n) - half, 0, n - window)
    idx = start[:, None] + np.arange(window)[None, :]  # (T, w)
    tau = t[idx] - t[:, None]
    scale = np.maximum(np.abs(tau).max(axis=1, keepdims=True), 1e-300)
    u = tau / scale  # well conditioned
    B = np.stack([np.ones_like(u), u, u * u], axis=2)  # (T, w, 3)
    coef = np.linalg.solve(np.einsum("twi,twj->tij", B, B), np.einsum("twi,twd->tid", B, pos[idx]))
    return coef[:, 1, :] / scale


def validate_demonstrations(demos: Sequence[Demonstration]) -> list[Demonstration]:
    """Check a set: non-empty, one dimension d (and one signal width m)."""
    demos = list(demos)
    if not demos:
        raise DemonstrationError("no demonstrations given (expected at least one)")
    first = demos[0]

    def width(demo: Demonstration) -> int | None:
        return None if demo.s is None else int(demo.s.shape[1])

    for d in demos[1:]:
        if d.dim != first.dim:
            raise DemonstrationError(
                f"mixed dimensions: {first.source} has d = {first.dim}, {d.source} has d = {d.dim}"
            )
        if width(d) != width(first):
            raise DemonstrationError(
                f"mixed signals: {first.source} has s width {width(first)}, "
                f"{d.source} has s width {width(d)}"
            )
    return demos


def stack_demonstrations(
    demos: Sequence[Demonstration], window: int = 7
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stack demonstrations into learner inputs.

    Returns
    -------
    X : array, shape (n, d)
        All positions.
    Xdot : array, shape (n, d)
        Velocities (estimated with :func:`estimate_velocities` when absent).
    groups : array of int, shape (n,)
        Index of the demonstration each row comes from.
    """
    demos = [estimate_velocities(d, window) for d in validate_demonstrations(demos)]
    X = np.concatenate([d.pos for d in demos])
    Xdot = np.concatenate([d.vel for d in demos])
    groups = np.concatenate([np.full(len(d), i) for i, d in enumerate(demos)])
    return X, Xdot, groups


def load_demonstrations(
    path: str | Path, min_points: int = MIN_POINTS
) -> list[Demonstration]:
    """Load demonstrations from an ``.npz`` file, a ``.csv`` file or a folder of them."""
    path = Path(path)
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() in (".npz", ".csv"))
        if not files:
            raise DemonstrationError(f"folder {path} holds no .npz or .csv demonstration files")
        demos = [d for f in files for d in load_demonstrations(f, min_points)]
    elif not path.is_file():
        raise DemonstrationError(f"demonstration file {path} not found")
    elif path.suffix.lower() == ".npz":
        demos = _load_npz(path, min_points)
    elif path.suffix.lower() == ".csv":
        demos = _load_csv(path, min_points)
    else:
        raise DemonstrationError(f"{path}: unknown demonstration format (expected .npz or .csv)")
    return validate_demonstrations(demos)


_ARRAY_NAME = re.compile(r"(t|pos|vel|s)(_\d+)?")  # the arrays a demonstration file holds


def _load_npz(path: Path, min_points: int) -> list[Demonstration]:
    data = read_npz(path, DemonstrationError, members=_ARRAY_NAME.fullmatch)
    names = set(data)
    indexed = {}
    for n in names:
        m = re.fullmatch(r"(t|pos|vel|s)_(\d+)", n)
        if m:
            indexed.setdefault(int(m.group(2)), {})[m.group(1)] = n
    plain = names & {"t", "pos", "vel", "s"}
    if plain and indexed:
        raise DemonstrationError(
            f"{path}: mixes single-demonstration arrays {sorted(plain)} with indexed ones; "
            "use either t, pos[, vel, s] or t_0, pos_0, ..."
        )
    if plain:
        groups = {0: {k: k for k in plain}}
    elif indexed:
        if sorted(indexed) != list(range(len(indexed))):
            raise DemonstrationError(
                f"{path}: demonstration indices {sorted(indexed)} must run "
                f"0..{len(indexed) - 1}"
            )
        groups = indexed
    else:
        raise DemonstrationError(
            f"{path}: no arrays 't' and 'pos' (or 't_0', 'pos_0', ...); found {sorted(names)}"
        )
    demos = []
    for i in sorted(groups):
        g = groups[i]
        src = str(path) if plain else f"{path}[demo {i}]"
        for req in ("t", "pos"):
            if req not in g:
                suffix = "" if plain else f"_{i}"
                raise DemonstrationError(f"{src}: array '{req}{suffix}' missing")
        arrays = {key: data[name] for key, name in g.items()}
        demos.append(
            Demonstration.from_arrays(
                arrays["t"], arrays["pos"], arrays.get("vel"), arrays.get("s"),
                source=src, min_points=min_points,
            )
        )
    return demos


def read_csv_rows(path: Path, error: type[DataError] = DataError) -> list[list[str]]:
    """Non-empty, non-comment rows of a text CSV file (binary or unreadable files raise)."""
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            return [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise error(f"{path}: not a readable text CSV file ({exc})", path) from exc


def _load_csv(path: Path, min_points: int) -> list[Demonstration]:
    rows = read_csv_rows(path, DemonstrationError)
    if not rows:
        raise DemonstrationError(f"{path}: empty CSV (expected a header t, x0, x1, ...)")
    header = [h.strip() for h in rows[0]]
    col = {h: i for i, h in enumerate(header)}

    def series(prefix: str) -> list[int]:
        idx = []
        while f"{prefix}{len(idx)}" in col:
            idx.append(col[f"{prefix}{len(idx)}"])
        return idx

    xs, vs, ss = series("x"), series("v"), series("s")
    if "t" not in col or not xs:
        raise DemonstrationError(
            f"{path}: header {header} needs columns 't' and 'x0'[, 'x1', ...]"
        )
    if vs and len(vs) != len(xs):
        raise DemonstrationError(
            f"{path}: {len(vs)} velocity columns v0.. for {len(xs)} position columns x0.."
        )
    known = {"t", "demo"} | {header[i] for i in xs + vs + ss}
    unknown = [h for h in header if h not in known]
    if unknown:
        raise DemonstrationError(
            f"{path}: unknown columns {unknown} (expected t, x0.., v0.., s0.., demo)"
        )
    body = rows[1:]
    if not body:
        raise DemonstrationError(f"{path}: header only, expected data rows below it", path)
    values = np.empty((len(body), len(header)))
    for r, row in enumerate(body):
        if len(row) != len(header):
            raise DemonstrationError(
                f"{path}: data row {r + 1} has {len(row)} fields, header has {len(header)}"
            )
        for c, field in enumerate(row):
            try:
                values[r, c] = float(field)
            except ValueError:
                raise DemonstrationError(
                    f"{path}: data row {r + 1}, column {header[c]!r}: {field!r} is not a number"
                ) from None
    if "demo" in col:
        ids = values[:, col["demo"]]
        order = list(dict.fromkeys(ids.tolist()))
        parts = [(f"{path}[demo {int(k)}]", ids == k) for k in order]
    else:
        parts = [(str(path), np.ones(len(body), dtype=bool))]
    demos = []
    for src, mask in parts:
        v = values[mask]
        demos.append(
            Demonstration.from_arrays(
                v[:, col["t"]], v[:, xs], v[:, vs] if vs else None, v[:, ss] if ss else None,
                source=src, min_points=min_points,
            )
        )
    return demos


def save_demonstrations(path: str | Path, demos: Sequence[Demonstration]) -> Path:
    """Write demonstrations to ``.npz`` (indexed layout) or ``.csv`` (with a ``demo`` column)."""
    path = Path(path)
    demos = validate_demonstrations(demos)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".npz":
        arrays = {}
        for i, d in enumerate(demos):
            arrays[f"t_{i}"] = d.t
            arrays[f"pos_{i}"] = d.pos
            if d.vel is not None:
                arrays[f"vel_{i}"] = d.vel
            if d.s is not None:
                arrays[f"s_{i}"] = d.s
        np.savez(path, **arrays)
    elif path.suffix.lower() == ".csv":
        has_v = all(d.vel is not None for d in demos)
        m = 0 if demos[0].s is None else demos[0].s.shape[1]
        dim = demos[0].dim
        header = (["demo", "t"] + [f"x{j}" for j in range(dim)]
                  + ([f"v{j}" for j in range(dim)] if has_v else []) + [f"s{j}" for j in range(m)])
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for i, d in enumerate(demos):
                cols = [np.full(len(d), i), d.t, *d.pos.T]
                if has_v:
                    cols += list(d.vel.T)
                if m:
                    cols += list(d.s.T)
                for row in np.column_stack(cols):
                    w.writerow([str(int(row[0]))] + [repr(float(x)) for x in row[1:]])
    else:
        raise DemonstrationError(f"{path}: unknown demonstration format (expected .npz or .csv)")
    return path
