"""A batch: several payloads of one key in one Zenoh sample (lockstep sites only).

On the lockstep clock a site's 1 kHz outputs are needed by the others only at the next
hand-off, so it sends them together there: one `put` per quantum instead of one per cycle,
which is most of what a cycle costs in Zenoh. Each element is a complete payload (a msgpack
map with its schema and version), so a receiver or the recorder handles it exactly as if it
had come alone. The batch itself is a msgpack array of those payloads as bin values, and
its encoding names the schema of the elements under a media type of its own.
"""

from __future__ import annotations

import ormsgpack

from schemas.base import Message
from schemas.encoding import MEDIA_TYPE
from schemas.errors import MalformedPayload

BATCH_MEDIA_TYPE = "application/x-pleura-batch"


def batch_encoding(cls: type[Message]) -> str:
    return f"{BATCH_MEDIA_TYPE};{cls.SCHEMA}/{cls.VERSION}"


def element_encoding(encoding: str) -> str | None:
    """The encoding of a batch's elements, or None if `encoding` is not a batch's."""
    media, sep, schema = encoding.partition(";")
    if media != BATCH_MEDIA_TYPE:
        return None
    return f"{MEDIA_TYPE}{sep}{schema}"


BATCH_FIRST_BYTES = frozenset([*range(0x90, 0xA0), 0xDC, 0xDD])
"""A message is a msgpack map; a batch is a msgpack array: its first byte is one of these."""


def is_batch(payload: bytes) -> bool:
    return bool(payload) and payload[0] in BATCH_FIRST_BYTES


def pack_batch(payloads: list[bytes]) -> bytes:
    return ormsgpack.packb(payloads)


def unpack_batch(payload: bytes) -> list[bytes]:
    """The element payloads of a batch; MalformedPayload if it is not a list of payloads."""
    try:
        elements = ormsgpack.unpackb(payload)
    except Exception as exc:
        raise MalformedPayload(f"batch is not valid msgpack: {exc}") from exc
    if not isinstance(elements, list) or not all(isinstance(e, bytes) for e in elements):
        raise MalformedPayload("batch is not an array of payloads (msgpack bin)")
    if not elements:
        raise MalformedPayload("batch is empty")
    return elements


def payloads_in(payload: bytes) -> list[bytes]:
    """The message payloads a sample carries: itself, or a batch's elements."""
    return unpack_batch(payload) if is_batch(payload) else [payload]
