"""A fast accept-path for flat 1 kHz messages, compiled from the pydantic models.

At 1 kHz, with cold caches between cycles, pydantic's validation of a FollowerState costs
20–25 µs here, most of the transport's budget. For flat messages (numbers, bools, strings,
literals, fixed vectors, number lists) this module derives a msgspec Struct with the same
fields and constraints from the model itself and decodes and validates in C. Finite floats
become the bounds ±float max, which NaN and ±inf fail.

It only ever *accepts*: any payload msgspec refuses goes through the pydantic path, which
accepts it or raises the specific error. Tests check that both paths agree.
"""

from __future__ import annotations

import sys
import types
import typing
from typing import Annotated, Any, Literal

import msgspec
from annotated_types import Ge, Gt, Le, Lt
from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

FLOAT_MAX = sys.float_info.max
_asdict = msgspec.structs.asdict
_new = object.__new__


def _metadata(meta: list[Any]) -> dict[str, Any]:
    bounds: dict[str, Any] = {}
    for m in meta:
        for attr, key in ((Ge, "ge"), (Gt, "gt"), (Le, "le"), (Lt, "lt")):
            if isinstance(m, attr):
                bounds[key] = getattr(m, key)
    return bounds


def _translate(annotation: Any, meta: list[Any]) -> Any:
    """The msgspec type for a pydantic annotation; raises TypeError when unsupported."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is Annotated:
        inner, *extra = args
        more: list[Any] = []
        for m in extra:
            more.extend(m.metadata if isinstance(m, FieldInfo) else [m])
        return _translate(inner, [*meta, *more])
    finite = any(getattr(m, "allow_inf_nan", None) is False for m in meta)
    bounds = _metadata(meta)
    if annotation is float:
        if finite:
            # Finite = within ±FLOAT_MAX, on each side the model has no bound of its own.
            if "ge" not in bounds and "gt" not in bounds:
                bounds["ge"] = -FLOAT_MAX
            if "le" not in bounds and "lt" not in bounds:
                bounds["le"] = FLOAT_MAX
        return Annotated[float, msgspec.Meta(**bounds)] if bounds else float
    if annotation is int:
        return Annotated[int, msgspec.Meta(**bounds)] if bounds else int
    if annotation in (bool, str):
        if bounds or any(isinstance(m, FieldInfo) for m in meta):
            raise TypeError("constrained bool/str")
        return annotation
    if origin is Literal and all(type(a) is str for a in args):
        return annotation
    if origin in (types.UnionType, typing.Union) and len(args) == 2 and type(None) in args:
        inner = next(a for a in args if a is not type(None))
        return _translate(inner, meta) | None
    if origin is tuple and args and Ellipsis not in args and not bounds:
        return tuple[tuple(_translate(a, []) for a in args)]  # type: ignore[misc]
    if origin is list and len(args) == 1 and not bounds:
        return list[_translate(args[0], [])]  # type: ignore[misc]
    if origin is dict and len(args) == 2 and args[0] is str and not bounds:
        return dict[str, _translate(args[1], [])]  # type: ignore[misc]
    raise TypeError(f"no fast path for {annotation!r}")


# A model's instance state lives in BaseModel's four slots. Setting them through their
# descriptors, bound once, builds an instance without a lookup along the model's MRO per
# slot: cold, between two 1 kHz samples, those lookups cost more than msgspec's decoding.
_SET_DICT = BaseModel.__dict__["__dict__"].__set__
_SET_FIELDS_SET = BaseModel.__dict__["__pydantic_fields_set__"].__set__
_SET_EXTRA = BaseModel.__dict__["__pydantic_extra__"].__set__
_SET_PRIVATE = BaseModel.__dict__["__pydantic_private__"].__set__


class FastDecoder:
    """Decodes one schema's payloads straight into its pydantic model, or returns None."""

    def __init__(self, model: type[BaseModel], struct: type[msgspec.Struct], names: list[str]):
        self.model = model
        self.names = names
        self._decoder = msgspec.msgpack.Decoder(struct)
        self._all_fields = frozenset(names)

    @classmethod
    def compile(cls, model: type[BaseModel]) -> FastDecoder | None:
        schema, version = getattr(model, "SCHEMA", None), getattr(model, "VERSION", None)
        if not isinstance(schema, str) or not isinstance(version, str):
            return None
        # The payload's schema tag, checked by msgspec in C: any other name or version (an
        # older minor one included) is the slow path's to accept or explain.
        fields: list[tuple[Any, ...]] = [
            ("schema_", Literal[schema], msgspec.field(name="_schema")),
            ("version_", Literal[version], msgspec.field(name="_v")),
        ]
        if model.__pydantic_post_init__ is not None or model.__private_attributes__:
            return None  # an instance built here would skip them
        names = []
        for name, info in model.model_fields.items():
            if info.alias not in (None, name):
                return None
            try:
                kind = _translate(info.annotation, list(info.metadata))
            except TypeError:
                return None
            if info.default_factory is not None:
                fields.append((name, kind, msgspec.field(default_factory=info.default_factory)))
            elif info.default is PydanticUndefined:
                fields.append((name, kind))
            else:
                if isinstance(info.default, (list, dict, set)):
                    return None
                fields.append((name, kind, msgspec.field(default=info.default)))
            names.append(name)
        # kw_only keeps the model's field order (required and defaulted fields mixed), so a
        # re-encoded message has the same bytes as the original.
        struct = msgspec.defstruct(
            f"Fast{model.__name__}", fields, kw_only=True, forbid_unknown_fields=False
        )
        return cls(model, struct, names)

    def decode(self, payload: bytes) -> BaseModel | None:
        """The validated model, or None when the slow path must decide (a schema tag other
        than the model's own, exactly, included)."""
        try:
            struct = self._decoder.decode(payload)
        except (msgspec.ValidationError, msgspec.DecodeError):
            return None
        values = _asdict(struct)
        del values["schema_"], values["version_"]
        instance = _new(self.model)
        _SET_DICT(instance, values)
        _SET_FIELDS_SET(instance, set(self._all_fields))
        _SET_EXTRA(instance, None)
        _SET_PRIVATE(instance, None)
        return instance


_CACHE: dict[type[BaseModel], FastDecoder | None] = {}


def fast_decoder(model: type[BaseModel]) -> FastDecoder | None:
    if model not in _CACHE:
        _CACHE[model] = FastDecoder.compile(model)
    return _CACHE[model]
