"""JSON encoding of log messages: numpy arrays and scalars in, strict JSON out.

The common case (finite floats, numpy arrays, numpy scalars) is one call to
the C encoder of :mod:`json`; only a message that holds a NaN or an infinity
takes the slow path, which walks it and writes ``null`` in their place (JSON
has no NaN).
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

_SEPARATORS = (",", ":")


def _default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, (tuple, set, frozenset)):
        return list(obj)
    raise TypeError(
        f"cannot encode a {type(obj).__name__} as JSON; expected dict, list, str, number, "
        "bool, None, numpy array or numpy scalar"
    )


def to_jsonable(obj: Any) -> Any:
    """A copy of ``obj`` made of plain JSON types, non-finite floats as None.

    Parameters
    ----------
    obj : any
        Nested dicts / lists / tuples of str, numbers, bools, None, numpy
        arrays and numpy scalars. Dict keys must be strings.

    Returns
    -------
    plain : any
        The same structure with lists, Python scalars and ``None`` for NaN
        and +-inf.
    """
    if isinstance(obj, dict):
        out = {}
        for key, value in obj.items():
            out[key] = to_jsonable(value)
        return out
    if isinstance(obj, float):  # includes numpy.float64
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, (str, bool, int)) or obj is None:
        return obj
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    return to_jsonable(_default(obj))


def encode_message(message: dict) -> bytes:
    """Encode one message as compact UTF-8 JSON.

    Parameters
    ----------
    message : dict
        The message; see :func:`to_jsonable` for what it may hold.

    Returns
    -------
    data : bytes
        Strict JSON (no NaN / Infinity tokens).

    Raises
    ------
    TypeError
        If the message is not a dict or holds a value JSON cannot represent.
    """
    if not isinstance(message, dict):
        raise TypeError(f"a message must be a dict, got {type(message).__name__}")
    try:
        text = json.dumps(message, default=_default, allow_nan=False, separators=_SEPARATORS)
    except ValueError:  # a NaN or an infinity somewhere
        text = json.dumps(to_jsonable(message), allow_nan=False, separators=_SEPARATORS)
    return text.encode("utf-8")


def decode_message(data: bytes) -> dict:
    """Decode one JSON message (json.loads only: nothing in a log executes code).

    Raises
    ------
    ValueError
        If the bytes are not a JSON object.
    """
    obj = json.loads(data)
    if not isinstance(obj, dict):
        raise ValueError(f"expected a JSON object, got {type(obj).__name__}")
    return obj
