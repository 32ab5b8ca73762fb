"""What a subscription hands on: a validated message with where and when it arrived."""

from __future__ import annotations

from typing import Generic, TypeVar

import msgspec

from schemas import Message
from services.site.sequence_tracker import SeqVerdict

M = TypeVar("M", bound=Message)


class Received(msgspec.Struct, Generic[M]):
    """A validated message with where and when it arrived (after the network model).

    `message` is the pydantic message, or for a flat schema its read-only twin (the same
    fields and class constants: schemas.fast_decoder). A msgspec Struct rather than a
    dataclass: one is built per sample, and a Struct's constructor is C, where a
    dataclass's `__init__` is a Python call (~2 µs cold at 1 kHz)."""

    message: M
    key: str
    recv_ns: int
    verdict: SeqVerdict
