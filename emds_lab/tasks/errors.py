"""The error of a bad config value or key (exit code 2 at the command line)."""

from __future__ import annotations

from typing import Any

_NO_VALUE = object()


def shown(value: Any) -> str:
    """A config value as the error message shows it (short, one line)."""
    text = repr(value) if isinstance(value, str) else str(value)
    text = " ".join(text.split())
    return text if len(text) <= 120 else text[:117] + "..."


class ConfigError(ValueError):
    """A config value or key is wrong.

    ``ConfigError(key, expected, got)`` reads ``<key>: expected <expected>, got <got>``;
    ``ConfigError(message)`` keeps a message that already says all that.
    """

    def __init__(self, key: str, expected: str | None = None, got: Any = _NO_VALUE) -> None:
        self.key = key if expected is not None else None
        self.expected, self.got = expected, got
        if expected is None:
            message = key
        elif got is _NO_VALUE:
            message = f"{key}: expected {expected}"
        else:
            message = f"{key}: expected {expected}, got {shown(got)}"
        super().__init__(" ".join(str(message).split()))

    def at(self, key: str) -> ConfigError:
        """The same error reported at ``key`` (e.g. the key whose interpolation failed)."""
        if self.expected is None:
            return ConfigError(f"{key}: {self}")
        return ConfigError(key, self.expected, self.got)


def is_input_error(err: BaseException) -> bool:
    """Whether an exception from a builder, a loader or a learner means bad input.

    Bad input is a :class:`ConfigError`, any other ``ValueError`` (the learning layer's
    ``DataError`` among them: a damaged or malformed file) and a missing file. Anything
    else (``TypeError``, ``KeyError``, ``RuntimeError``, numpy's ``LinAlgError``, ...) is a
    failure of the run itself, reported with its traceback.
    """
    import numpy as np

    if isinstance(err, np.linalg.LinAlgError):
        return False
    return isinstance(err, (ValueError, FileNotFoundError, IsADirectoryError))


def as_config_error(err: BaseException, key: str) -> ConfigError:
    """An input error of the component at ``key`` as a :class:`ConfigError`."""
    if isinstance(err, ConfigError):
        return err
    return ConfigError(f"{key}: {err}")


def strict_json(value: Any) -> Any:
    """``value`` with every non-finite float (NaN, inf) replaced by None, recursively, so
    ``json.dumps(..., allow_nan=False)`` writes strict JSON (``null``)."""
    import math

    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    return value
