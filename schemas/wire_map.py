"""The wire map a sender fills in: a message's payload map before its values are set."""

from __future__ import annotations

from typing import Any

from schemas.base import SCHEMA_FIELD, VERSION_FIELD


class _Required:
    """A required field's value in a `blank_map` until the sender sets it (unpackable)."""

    __slots__ = ()

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()


def blank_map(cls: Any) -> tuple[dict[str, Any], tuple[tuple[str, Any], ...]]:
    """The wire map of a `cls` message before a sender fills it in: every field in the
    model's order, with its default or REQUIRED, then the schema tag; and the fields whose
    default comes from a factory (a fresh value per message: not in the map's copy)."""
    blank: dict[str, Any] = {}
    factories = []
    for name, info in cls.model_fields.items():
        if info.default_factory is not None:
            factories.append((name, info.default_factory))
            blank[name] = REQUIRED
        elif info.is_required():
            blank[name] = REQUIRED
        else:
            blank[name] = info.default
    blank[SCHEMA_FIELD] = cls.SCHEMA
    blank[VERSION_FIELD] = cls.VERSION
    return blank, tuple(factories)
