"""Decode protobuf messages of a log (the Foxglove SDK's ``foxglove.*`` types) into dicts.

A protobuf channel's schema record holds a ``FileDescriptorSet``: a
description of the message fields, which is data. The message class is built
from it with protobuf's own descriptor pool and message factory (no code from
the file runs), and a decoded message is turned into a plain dict of Foxglove's
JSON form, the shape of the project's JSON topics too, so every reader of a log
sees one shape whatever the encoding:

- times and durations ``{"sec": int, "nsec": int}``,
- enums as their integer value,
- ``bytes`` as base64 text (Foxglove's JSON form, e.g. ``PointCloud.data``),
- every field present: proto3 defaults for unset scalars, ``[]`` for empty repeated
  fields, ``{"sec": 0, "nsec": 0}`` for unset times and ``None`` for any other unset
  message (an empty message of a deep schema would otherwise expand into every default
  sub-message).

The schema is checked against the budgets of :mod:`emds_lab.budgets` before a class is
built from it: its size, the number of message types, the fields of each and how deep
message types nest (a type that contains itself is refused).
"""

from __future__ import annotations

import base64
import hashlib
from functools import lru_cache
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.descriptor import Descriptor, FieldDescriptor
from google.protobuf.message import DecodeError, Message

from emds_lab import budgets
from emds_lab.budgets import BudgetError, mib

_TIME_TYPES = {"google.protobuf.Timestamp", "google.protobuf.Duration"}


def _add_files(pool: descriptor_pool.DescriptorPool,
               files: list[descriptor_pb2.FileDescriptorProto]) -> None:
    """Add the files to the pool, each after the files it imports."""
    by_name = {f.name: f for f in files}
    added: set[str] = set()

    def add(name: str, stack: tuple[str, ...] = ()) -> None:
        if name in added:
            return
        if name in stack:
            raise ValueError(f"protobuf schema imports form a cycle through {name!r}")
        proto = by_name.get(name)
        if proto is None:
            raise ValueError(f"protobuf schema imports {name!r}, which it does not include")
        for dep in proto.dependency:
            add(dep, stack + (name,))
        pool.Add(proto)
        added.add(name)

    for name in by_name:
        add(name)


def _check_schema(schema_name: str, schema_data: bytes,
                  files: list[descriptor_pb2.FileDescriptorProto]) -> None:
    """Raise BudgetError if the schema is over a budget (size, types, fields, nesting)."""
    where = f"schema {schema_name!r}"
    if len(schema_data) > budgets.SCHEMA_BYTES:
        raise BudgetError(f"{where} is {len(schema_data)} bytes, over the "
                          f"{mib(budgets.SCHEMA_BYTES)} schema budget")
    children: dict[str, list[str]] = {}
    todo = [(f".{f.package}" if f.package else "", m) for f in files for m in f.message_type]
    while todo:
        prefix, message = todo.pop()
        full = f"{prefix}.{message.name}"
        if len(message.field) > budgets.SCHEMA_FIELDS:
            raise BudgetError(f"{where}: message {full[1:]!r} has {len(message.field)} fields, "
                              f"over the {budgets.SCHEMA_FIELDS}-field schema budget")
        children[full] = [f.type_name for f in message.field
                          if f.type == FieldDescriptor.TYPE_MESSAGE]
        if len(children) > budgets.SCHEMA_TYPES:
            raise BudgetError(f"{where} holds more than {budgets.SCHEMA_TYPES} message types, "
                              "over the schema-types budget")
        todo.extend((full, nested) for nested in message.nested_type)
    depth: dict[str, int] = {}
    for root in children:  # depth of each type, iteratively (no recursion on the schema)
        stack = [(root, iter(children[root]))]
        on_stack = {root}
        while stack:
            name, kids = stack[-1]
            kid = next(kids, None)
            if kid is None:
                stack.pop()
                on_stack.discard(name)
                depth[name] = 1 + max((depth.get(k, 0) for k in children[name]), default=0)
                if depth[name] > budgets.SCHEMA_DEPTH:
                    raise BudgetError(f"{where}: message types nest more than "
                                      f"{budgets.SCHEMA_DEPTH} deep, over the "
                                      f"{budgets.SCHEMA_DEPTH}-level schema-depth budget")
            elif kid in on_stack:
                raise BudgetError(f"{where}: message {kid[1:]!r} contains itself, so its "
                                  f"nesting is over the {budgets.SCHEMA_DEPTH}-level "
                                  "schema-depth budget")
            elif kid in children and kid not in depth:
                stack.append((kid, iter(children[kid])))
                on_stack.add(kid)


class ProtobufDecoder:
    """Message classes built from schema records, cached by schema name and content."""

    def __init__(self) -> None:
        self._classes: dict[tuple[str, str], type[Message]] = {}

    def message_class(self, schema_name: str, schema_data: bytes) -> type[Message]:
        """The class of ``schema_name`` described by a serialized ``FileDescriptorSet``.

        Raises
        ------
        ValueError
            If the schema data is not a descriptor set holding that message.
        BudgetError
            If the schema is over a budget of :mod:`emds_lab.budgets`.
        """
        key = (schema_name, hashlib.sha1(schema_data).hexdigest())
        cls = self._classes.get(key)
        if cls is None:
            try:
                files = list(descriptor_pb2.FileDescriptorSet.FromString(schema_data).file)
                _check_schema(schema_name, schema_data, files)
                pool = descriptor_pool.DescriptorPool()
                _add_files(pool, files)
                desc = pool.FindMessageTypeByName(schema_name)
            except BudgetError:
                raise
            except (DecodeError, KeyError, TypeError, ValueError) as exc:
                raise ValueError(f"schema {schema_name!r} is not a protobuf descriptor set "
                                 f"holding that message ({exc})") from None
            cls = message_factory.GetMessageClass(desc)
            self._classes[key] = cls
        return cls

    def decode(self, schema_name: str, schema_data: bytes, data: bytes) -> dict:
        """One message as a plain dict (see the module docstring).

        Raises
        ------
        ValueError
            If the schema or the message bytes cannot be decoded.
        """
        cls = self.message_class(schema_name, schema_data)
        try:
            message = cls.FromString(data)
        except DecodeError as exc:
            raise ValueError(f"not a valid {schema_name} protobuf message ({exc})") from None
        return to_dict(message)


_SCALAR, _BYTES, _TIME, _MESSAGE = range(4)


def _kind(field: FieldDescriptor) -> int:
    if field.type == FieldDescriptor.TYPE_MESSAGE:
        return _TIME if field.message_type.full_name in _TIME_TYPES else _MESSAGE
    return _BYTES if field.type == FieldDescriptor.TYPE_BYTES else _SCALAR


def _is_repeated(field: FieldDescriptor) -> bool:
    if hasattr(field, "is_repeated"):  # protobuf >= 5.29 (``label`` is deprecated)
        return bool(field.is_repeated)
    return field.label == FieldDescriptor.LABEL_REPEATED


@lru_cache(maxsize=None)
def _fields(desc: Descriptor) -> tuple[tuple[str, int, bool], ...]:
    """(name, kind, repeated) of every field of a message type."""
    return tuple((f.name, _kind(f), _is_repeated(f)) for f in desc.fields)


def _value(kind: int, value: Any) -> Any:
    if kind == _SCALAR:
        return value
    if kind == _MESSAGE:
        return to_dict(value)
    if kind == _TIME:
        return {"sec": int(value.seconds), "nsec": int(value.nanos)}
    return base64.b64encode(value).decode("ascii")


def to_dict(message: Message) -> dict:
    """A protobuf message as a dict of plain values, every field present (unset messages
    other than times as None, see the module docstring)."""
    out: dict[str, Any] = {}
    for name, kind, repeated in _fields(message.DESCRIPTOR):
        if repeated:
            value = getattr(message, name)
            out[name] = list(value) if kind == _SCALAR else [_value(kind, v) for v in value]
        elif kind == _MESSAGE and not message.HasField(name):
            out[name] = None
        else:
            out[name] = _value(kind, getattr(message, name))
    return out
