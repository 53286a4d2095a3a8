"""JSON encoding of log messages: numpy arrays and scalars in, strict JSON out.

:func:`encode_message` is one call to orjson (numpy arrays and scalars
natively; NaN and +-inf written as ``null``, as JSON has no NaN).
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import orjson

_ORJSON_OPTIONS = orjson.OPT_SERIALIZE_NUMPY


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


def _orjson_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):  # a dtype or layout orjson does not take natively
        return obj.tolist()
    return _default(obj)


def encode_message(message: dict) -> bytes:
    """Encode one message as compact UTF-8 JSON (orjson).

    Parameters
    ----------
    message : dict
        The message; see :func:`to_jsonable` for what it may hold.

    Returns
    -------
    data : bytes
        Strict JSON (no NaN / Infinity tokens: they become ``null``).

    Raises
    ------
    TypeError
        If the message is not a dict or holds a value JSON cannot represent.
    """
    if not isinstance(message, dict):
        raise TypeError(f"a message must be a dict, got {type(message).__name__}")
    try:
        return orjson.dumps(message, default=_orjson_default, option=_ORJSON_OPTIONS)
    except orjson.JSONEncodeError as exc:
        cause = exc.__cause__
        raise TypeError(str(cause) if cause is not None else str(exc)) from None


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
