"""msgpack codec for the wire contract.

Every payload is a msgpack map holding the message's fields plus "_schema" (name) and "_v"
(version "major.minor"). Decoding checks the schema and version before validating the fields
and turns every failure into one specific `PayloadError` subclass.
"""

from __future__ import annotations

import functools
from typing import Any, TypeVar

import numpy as np
import ormsgpack
from pydantic import BaseModel, ValidationError

from schemas import errors
from schemas.base import SCHEMA_FIELD, VERSION_FIELD, Message, schema_class
from schemas.bulk_array import to_wire

M = TypeVar("M", bound=Message)

pack_fields = functools.partial(ormsgpack.packb, option=ormsgpack.OPT_SERIALIZE_NUMPY)
"""The bytes of a wire map (the fields plus SCHEMA_FIELD and VERSION_FIELD). A C partial,
so the 1 kHz senders that fill the map themselves (`Publisher.send_fields`) pay no Python
call."""

pack_plain_fields = ormsgpack.packb
"""`pack_fields` for maps of plain Python values only (TypeError on a numpy value). Without
the numpy option, ormsgpack packs a FollowerState in 6–8 µs, cold, where it takes 11–13."""


def _plain(value: Any) -> Any:
    if isinstance(value, BaseModel):
        return {k: _plain(v) for k, v in value.__dict__.items()}
    if isinstance(value, np.ndarray):
        return to_wire(value)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, np.generic):
        return value.item()
    return value


def to_dict(message: Message) -> dict[str, Any]:
    """The wire map of a message (bulk arrays as dtype/shape/bytes maps)."""
    if message.HAS_BULK:
        fields = {k: _plain(v) for k, v in message.__dict__.items()}
    else:
        fields = dict(message.__dict__)
    fields[SCHEMA_FIELD] = message.SCHEMA
    fields[VERSION_FIELD] = message.VERSION
    return fields


def encode(message: Message) -> bytes:
    return pack_fields(to_dict(message))


def peek_schema(payload: bytes | bytearray | memoryview) -> tuple[str, str]:
    """Schema name and version of a payload without validating its fields."""
    fields = _unpack(payload)
    return str(fields.get(SCHEMA_FIELD, "")), str(fields.get(VERSION_FIELD, ""))


def _unpack(payload: bytes | bytearray | memoryview) -> dict[str, Any]:
    try:
        fields = ormsgpack.unpackb(payload)
    except Exception as exc:  # any failure to unpack means the bytes are not msgpack
        raise errors.MalformedPayload(f"not a msgpack payload: {exc}") from None
    if not isinstance(fields, dict):
        raise errors.MalformedPayload(f"payload is a msgpack {type(fields).__name__}, not a map")
    return fields


_RESOLVED: dict[tuple[str, str], type[Message]] = {}


def _resolve(name: Any, version: Any) -> type[Message]:
    """The class for (schema, version), with the specific error when there is none."""
    if not isinstance(name, str) or not name:
        raise errors.UnknownSchema("payload names no schema (field _schema)")
    cls = schema_class(name)
    if cls is None:
        raise errors.UnknownSchema(f"unknown schema {name!r}", schema=name)
    if _major(version, name) > cls.major():
        raise errors.NewerMajorVersion(
            f"{name} version {version} is newer than supported {cls.VERSION}", schema=name
        )
    if isinstance(version, str):
        _RESOLVED[(name, version)] = cls
    return cls


def decode(payload: bytes | bytearray | memoryview, expected: type[M] | None = None) -> M | Message:
    """Decode and validate a payload into its pydantic message; raise the specific
    `PayloadError` on failure. (A site's subscriptions decode flat schemas in C first:
    fast_decoder.py.)"""
    fields = _unpack(payload)
    name = fields.pop(SCHEMA_FIELD, None)
    version = fields.pop(VERSION_FIELD, None)
    try:
        cls = _RESOLVED.get((name, version)) or _resolve(name, version)
    except TypeError:  # unhashable schema name or version
        cls = _resolve(name, version)
    if expected is not None and cls is not expected:
        raise errors.UnexpectedSchema(f"expected {expected.SCHEMA}, got {name}", schema=name)
    try:
        return cls.__pydantic_validator__.validate_python(fields)
    except ValidationError as exc:
        raise _specific(exc, name) from None


def _major(version: Any, name: str) -> int:
    try:
        return int(str(version).split(".")[0])
    except ValueError:
        raise errors.MalformedPayload(
            f"{name}: version {version!r} is not major.minor", schema=name
        ) from None


_PRIORITY: list[tuple[type[errors.PayloadError], tuple[str, ...]]] = [
    (errors.MissingField, ("missing",)),
    (errors.NonFinite, ("finite_number",)),
    (errors.WrongShape, ("array_shape", "too_short", "too_long", "tuple_type")),
    (errors.OutOfRange, ("greater_than", "greater_than_equal", "less_than", "less_than_equal")),
]


def _specific(exc: ValidationError, name: str) -> errors.PayloadError:
    """Map pydantic's error list to the most telling specific error."""
    details = exc.errors(include_url=False)
    for kind, types in _PRIORITY:
        for err in details:
            if err["type"] in types:
                if kind is errors.MissingField and isinstance(err["loc"][-1], int):
                    kind = errors.WrongShape  # a short fixed-length vector, not a field
                return _make(kind, err, name)
    return _make(errors.WrongType, details[0], name)


def _make(kind: type[errors.PayloadError], err: Any, name: str) -> errors.PayloadError:
    field = ".".join(str(p) for p in err["loc"])
    return kind(f"{name}.{field}: {err['msg']}", schema=name, field=field)
