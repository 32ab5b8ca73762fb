"""Base classes of the wire contract: every message names its schema and version.

Small fixed vectors are plain tuples of floats (msgpack float arrays on the wire); stream
messages carry the sender's epoch, sequence number and monotonic send time as flat fields,
because nested models cost microseconds per message at 1 kHz.
"""

from __future__ import annotations

from typing import Annotated, ClassVar

from pydantic import BaseModel, ConfigDict, Field

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = tuple[FiniteFloat, FiniteFloat, FiniteFloat]
Quat = tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat]
"""Unit quaternion in (w, x, y, z) order, as MuJoCo and viser use."""
Wrench = tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat]
"""Force (N) then torque (N·m)."""
JointVector = list[FiniteFloat]

SCHEMA_FIELD = "_schema"
VERSION_FIELD = "_v"
"""The payload keys of every message's schema name and version."""

INT64_MAX = 2**63 - 1
"""Epochs and sequence numbers fit a signed 64-bit integer, which every msgpack reader has."""

_REGISTRY: dict[str, type[Message]] = {}


class Message(BaseModel):
    """A message of the wire contract. Subclasses set SCHEMA and VERSION ("major.minor").

    Unknown fields are ignored so that a newer minor version still decodes; a newer major
    version is refused by the codec before validation.
    """

    model_config = ConfigDict(extra="ignore", arbitrary_types_allowed=True)

    SCHEMA: ClassVar[str] = ""
    VERSION: ClassVar[str] = "1.0"
    HAS_BULK: ClassVar[bool] = False
    """True when a field holds a bulk array or a nested model (slow path in the codec)."""
    SIM_TIMED: ClassVar[bool] = False
    """True when the message has a `sim_time_ns` field (set on the lockstep clock): a
    lockstep site then handles it at that simulated time, not when it arrives."""

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("SCHEMA"):
            if cls.SCHEMA in _REGISTRY and _REGISTRY[cls.SCHEMA] is not cls:
                raise TypeError(f"schema {cls.SCHEMA} registered twice")
            _REGISTRY[cls.SCHEMA] = cls

    @classmethod
    def major(cls) -> int:
        return int(cls.VERSION.split(".")[0])


class StreamMessage(Message):
    """A message of a stream: sender epoch (random per process start), sequence number
    within that epoch, and the sender's monotonic send time in nanoseconds."""

    epoch: int = Field(ge=0, le=INT64_MAX)
    seq: int = Field(ge=0, le=INT64_MAX)
    send_time_ns: int = Field(ge=0)


def registry() -> dict[str, type[Message]]:
    """Every registered schema by name (import `schemas` first to populate it)."""
    return dict(_REGISTRY)


def schema_class(name: str) -> type[Message] | None:
    return _REGISTRY.get(name)
