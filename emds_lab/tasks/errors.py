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
