"""A fast accept-path for flat 1 kHz messages, compiled from the pydantic models.

At 1 kHz, with cold caches between cycles, pydantic's validation of a FollowerState costs
20–25 µs here, most of the transport's budget. For flat messages (numbers, bools, strings,
literals, fixed vectors, number lists) this module derives a msgspec TypedDict with the same
fields and constraints from the model itself and decodes and validates in C. Finite floats
become the bounds ±float max, which NaN and ±inf fail.

It only ever *accepts*: any payload msgspec refuses goes through the pydantic path, which
accepts it or raises the specific error. Tests check that both paths agree.
"""

from __future__ import annotations

import sys
import types
import typing
from typing import Annotated, Any, Literal, NotRequired, TypedDict

import msgspec
from annotated_types import Ge, Gt, Le, Lt
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from schemas.base import SCHEMA_FIELD, VERSION_FIELD
from schemas.wire_map import blank_map

FLOAT_MAX = sys.float_info.max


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
# (The site's receive path builds instances inline, with these: FastDecoder.decode's steps.)
new_instance = object.__new__
set_dict = BaseModel.__dict__["__dict__"].__set__
set_fields_set = BaseModel.__dict__["__pydantic_fields_set__"].__set__
set_extra = BaseModel.__dict__["__pydantic_extra__"].__set__
set_private = BaseModel.__dict__["__pydantic_private__"].__set__

FAST_REFUSED = (msgspec.ValidationError, msgspec.DecodeError)
"""What `FastDecoder.decode_values` raises for a payload the slow path must decide."""


class FastDecoder:
    """Decodes one schema's payloads straight into its pydantic model, or returns None.

    msgspec decodes the payload into a plain dict (a TypedDict: the dict the model's
    `__dict__` becomes, with no intermediate object). A payload that carries every field, as
    pleura's senders send them, needs nothing more; one that leaves defaulted fields out has
    them filled in the model's field order."""

    def __init__(
        self,
        model: type[BaseModel],
        typed_dict: type,
        template: dict[str, Any],
        factories: dict[str, Any],
    ):
        self.model = model
        self.decode_values = msgspec.msgpack.Decoder(typed_dict).decode
        """The payload's validated fields and schema tag, as a dict (raises FAST_REFUSED)."""
        self.count = len(template)
        self.fields_set = set(template)
        """Every instance built here has every field set, and pydantic only ever adds a
        name to it (on assignment): one set serves them all, where a copy per sample would
        cost about a microsecond, cold."""
        self._template = template
        self._factories = factories

    @classmethod
    def compile(cls, model: type[BaseModel]) -> FastDecoder | None:
        schema, version = getattr(model, "SCHEMA", None), getattr(model, "VERSION", None)
        if not isinstance(schema, str) or not isinstance(version, str):
            return None
        if model.__pydantic_post_init__ is not None or model.__private_attributes__:
            return None  # an instance built here would skip them
        # The payload's schema tag, checked by msgspec in C: any other name or version (an
        # older minor one included) is the slow path's to accept or explain.
        keys: dict[str, Any] = {SCHEMA_FIELD: Literal[schema], VERSION_FIELD: Literal[version]}
        # The fill template: the sender's blank map without its tag. Its REQUIRED places are
        # always overwritten: msgspec requires those fields, and factories fill the others.
        blank, factories = blank_map(model)
        template = {name: blank[name] for name in model.model_fields}
        for name, info in model.model_fields.items():
            if info.alias not in (None, name) or name in keys:
                return None
            if isinstance(template[name], (list, dict, set)):
                return None  # shared by every instance: the model copies it, this would not
            try:
                kind = _translate(info.annotation, list(info.metadata))
            except TypeError:
                return None
            keys[name] = kind if info.is_required() else NotRequired[kind]
        typed_dict = TypedDict(f"Fast{model.__name__}", keys)  # type: ignore[operator]
        return cls(model, typed_dict, template, dict(factories))

    def decode(self, payload: bytes) -> BaseModel | None:
        """The validated model, or None when the slow path must decide (a schema tag other
        than the model's own, exactly, included)."""
        try:
            values = self.decode_values(payload)
        except FAST_REFUSED:
            return None
        del values[SCHEMA_FIELD], values[VERSION_FIELD]
        if len(values) != self.count:
            values = self.filled(values)
        instance = new_instance(self.model)
        set_dict(instance, values)
        set_fields_set(instance, self.fields_set)
        set_extra(instance, None)
        set_private(instance, None)
        return instance

    def filled(self, values: dict[str, Any]) -> dict[str, Any]:
        """`values` with the defaulted fields a payload left out, in the model's order."""
        filled = self._template.copy()
        for name, factory in self._factories.items():
            if name not in values:
                filled[name] = factory()
        filled.update(values)
        return filled


_CACHE: dict[type[BaseModel], FastDecoder | None] = {}


def fast_decoder(model: type[BaseModel]) -> FastDecoder | None:
    if model not in _CACHE:
        _CACHE[model] = FastDecoder.compile(model)
    return _CACHE[model]
