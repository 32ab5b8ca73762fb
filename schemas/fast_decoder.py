"""Flat 1 kHz messages decoded in C, into a read-only twin of their pydantic model.

Why: at 1 kHz, with caches gone cold between two samples, pydantic's validation of a
FollowerState costs 20–25 µs here, and building a model instance through pydantic's public
constructors (`model_construct`, `model_copy`) costs 4–8 µs more: most of the transport's
budget. For flat messages (numbers, bools, strings, literals, fixed vectors, number lists)
this module generates, from each pydantic model, a frozen msgspec Struct with the same
fields, the same constraints and the same class constants (its *twin*), and msgspec decodes
a payload straight into it: parsing, validation and the instance in one C call. Finite
floats become the bounds ±float max, which NaN and ±inf fail; the schema tag (`_schema`,
`_v`) must be the model's own, exactly.

A twin reads like its model (`state.tcp_position`, `state.SCHEMA`, `state.SIM_TIMED`); its
attributes cannot be reassigned (a list field is still a list: leave it as it came), and
`to_model()` gives the pydantic message where one is needed. A model whose checks a twin
cannot repeat (validators, constraints other than numeric bounds and finiteness, a
configuration other than the wire models' own) has no twin: pydantic decodes it.

It only ever *accepts*: any payload msgspec refuses goes to pydantic, which accepts it (the
twin is then built from pydantic's model) or raises the specific `PayloadError`. Tests check
that both paths agree.
"""

from __future__ import annotations

import dataclasses
import sys
import types
import typing
from collections.abc import Callable
from typing import Annotated, Any, Literal

import msgspec
from annotated_types import Ge, Gt, Le, Lt
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from schemas.base import SCHEMA_FIELD, VERSION_FIELD, Message
from schemas.codec import decode as decode_with_pydantic

FLOAT_MAX = sys.float_info.max

FAST_REFUSED = (msgspec.ValidationError, msgspec.DecodeError)
"""What `FastDecoder.decode_fast` raises for a payload pydantic must decide."""

PLAIN_CONFIG = {"extra": "ignore", "arbitrary_types_allowed": True}
"""The wire models' configuration (schemas.base.Message): the only one a twin reproduces
(unknown keys ignored, as msgspec does)."""

TAG_ATTRIBUTES = ("wire_schema", "wire_version")
"""A twin's attributes for the payload's `_schema` and `_v` (checked by msgspec)."""


BOUNDS = ((Ge, "ge"), (Gt, "gt"), (Le, "le"), (Lt, "lt"))


def _metadata(meta: list[Any]) -> dict[str, Any]:
    """The numeric bounds among a field's constraints; TypeError for any constraint a twin
    would not enforce (a length, a pattern, a validator...), so the model keeps that field."""
    bounds: dict[str, Any] = {}
    for m in meta:
        bound = next((key for kind, key in BOUNDS if isinstance(m, kind)), None)
        if bound is not None:
            bounds[bound] = getattr(m, bound)
        elif getattr(m, "allow_inf_nan", None) is not False:
            raise TypeError(f"no fast path for the constraint {m!r}")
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
    if origin in (types.UnionType, typing.Union) and len(args) == 2 and type(None) in args:
        inner = next(a for a in args if a is not type(None))
        return _translate(inner, meta) | None
    if bounds or finite:  # on a bool, a string or a container: not the twin's to check
        raise TypeError(f"no fast path for a constrained {annotation!r}")
    if annotation in (bool, str):
        return annotation
    if origin is Literal and all(type(a) is str for a in args):
        return annotation
    if origin is tuple and args and Ellipsis not in args:
        return tuple[tuple(_translate(a, []) for a in args)]  # type: ignore[misc]
    if origin is list and len(args) == 1:
        return list[_translate(args[0], [])]  # type: ignore[misc]
    if origin is dict and len(args) == 2 and args[0] is str:
        return dict[str, _translate(args[1], [])]  # type: ignore[misc]
    raise TypeError(f"no fast path for {annotation!r}")


def _to_model(twin: Any) -> Message:
    """The validated pydantic message of a twin."""
    model = type(twin).MODEL
    return model.model_validate({name: getattr(twin, name) for name in model.model_fields})


class FastDecoder:
    """Decodes one flat schema's payloads into its twin (see the module's docstring)."""

    def __init__(self, model: type[Message], twin: type[msgspec.Struct]) -> None:
        self.model = model
        self.twin = twin
        """The frozen msgspec Struct: the model's fields, then the two schema tags."""
        self.decode_fast: Callable[[bytes], Any] = msgspec.msgpack.Decoder(twin).decode
        """The payload's validated twin, in one C call (raises FAST_REFUSED)."""
        self._tags = dict(zip(TAG_ATTRIBUTES, (model.SCHEMA, model.VERSION), strict=True))

    @classmethod
    def compile(cls, model: type[Message]) -> FastDecoder | None:
        """The decoder for `model`, or None when a field has no fast equivalent."""
        schema, version = getattr(model, "SCHEMA", None), getattr(model, "VERSION", None)
        if not isinstance(schema, str) or not isinstance(version, str):
            return None
        if model.__pydantic_post_init__ is not None or model.__private_attributes__:
            return None  # a twin would skip them
        if dict(model.model_config) != PLAIN_CONFIG:
            return None  # strict, forbidding extras...: settings only pydantic applies
        decorators = model.__pydantic_decorators__  # (read only: what the model declares)
        if any(getattr(decorators, f.name) for f in dataclasses.fields(decorators)):
            return None  # validators (or serialisers) of the model's own: only it runs them
        fields: list[tuple[Any, ...]] = []
        for name, info in model.model_fields.items():
            if info.alias not in (None, name) or name in TAG_ATTRIBUTES:
                return None
            try:
                kind = _translate(info.annotation, list(info.metadata))
            except TypeError:
                return None
            if info.default_factory is not None:
                fields.append((name, kind, msgspec.field(default_factory=info.default_factory)))
            elif info.is_required():
                fields.append((name, kind))
            elif isinstance(info.default, (list, dict, set)):
                return None  # one default shared by every twin: leave it to the model
            else:
                fields.append((name, kind, info.default))
        # The schema tag, checked by msgspec in C: any other name or version (an older
        # minor one included) is pydantic's to accept or explain.
        fields.append(("wire_schema", Literal[schema], msgspec.field(name=SCHEMA_FIELD)))
        fields.append(("wire_version", Literal[version], msgspec.field(name=VERSION_FIELD)))
        constants = {
            "SCHEMA": schema,
            "VERSION": version,
            "HAS_BULK": False,
            "SIM_TIMED": bool(getattr(model, "SIM_TIMED", False)),
            "MODEL": model,
            "to_model": _to_model,
        }
        twin = msgspec.defstruct(
            f"{model.__name__}Twin",
            fields,
            kw_only=True,  # fields keep the model's order, defaults or not
            frozen=True,  # its attributes read-only, as a received message's should be
            gc=False,  # flat values only: nothing for the cycle collector to find
            namespace=constants,
            module=__name__,
        )
        return cls(model, twin)

    def twin_of(self, message: BaseModel) -> Any:
        """The twin of a message pydantic accepted (the tag is the model's own)."""
        return self.twin(**dict(message), **self._tags)

    def decode(self, payload: bytes) -> Any:
        """The twin of any valid payload: msgspec's, or built from what pydantic accepts of
        what msgspec refuses; raises the specific PayloadError otherwise."""
        try:
            return self.decode_fast(payload)
        except FAST_REFUSED:
            return self.decode_refused(payload)

    def decode_refused(self, payload: bytes) -> Any:
        """`decode` of a payload msgspec already refused: pydantic's twin, or its error."""
        return self.twin_of(decode_with_pydantic(payload, self.model))


_CACHE: dict[type[Message], FastDecoder | None] = {}


def fast_decoder(model: type[Message]) -> FastDecoder | None:
    """The FastDecoder of a flat schema, or None (bulk arrays, nested models: pydantic)."""
    if model not in _CACHE:
        _CACHE[model] = None if model.HAS_BULK else FastDecoder.compile(model)
    return _CACHE[model]


def decode_received(payload: bytes, expected: type[Message] | None) -> Any:
    """A payload as a site delivers it: the twin of a flat schema, the pydantic message of
    any other (or of any schema, with `expected` None); raises the specific PayloadError."""
    fast = fast_decoder(expected) if expected is not None else None
    if fast is None:
        return decode_with_pydantic(payload, expected)
    return fast.decode(payload)
