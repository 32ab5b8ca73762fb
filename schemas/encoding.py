"""The Zenoh encoding string names the schema, so a recorder needs no decoding."""

from __future__ import annotations

from schemas.base import Message

MEDIA_TYPE = "application/msgpack"


def encoding_for(cls: type[Message]) -> str:
    return f"{MEDIA_TYPE};{cls.SCHEMA}/{cls.VERSION}"


def parse_encoding(encoding: str) -> tuple[str, str] | None:
    """(schema, version) from an encoding string, or None if it is not one of ours."""
    media, _, schema = encoding.partition(";")
    if media != MEDIA_TYPE or "/" not in schema:
        return None
    name, _, version = schema.rpartition("/")
    return name, version
