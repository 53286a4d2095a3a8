"""Building the sim's config dataclasses from plain mappings (YAML nodes), with clear errors."""

from __future__ import annotations

from typing import Any, TypeVar

T = TypeVar("T")


def dataclass_from_dict(cls: type[T], data: dict[str, Any], where: str, **nested: Any) -> T:
    """``cls(**data)`` after checking the keys; lists become tuples (the fields are tuples).

    Parameters
    ----------
    cls : dataclass type
    data : mapping
        Plain values, e.g. from ``OmegaConf.to_container``.
    where : str
        The config key named in errors (``"plant"``, ``"world.objects[0]"``).
    nested : values that replace entries of ``data`` (already built sub-configs).

    Raises
    ------
    ValueError
        For unknown keys, naming them, ``where`` and the allowed keys.
    """
    known = set(cls.__dataclass_fields__)
    unknown = set(data) - known
    if unknown:
        raise ValueError(f"{where}: unknown keys {sorted(unknown)}; allowed: {sorted(known)}")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items() if k not in nested}
    return cls(**values, **nested)
