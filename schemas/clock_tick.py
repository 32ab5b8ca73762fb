"""Lockstep clock: the follower's simulation time drives the other sites."""

from __future__ import annotations

from typing import ClassVar

from pydantic import Field

from schemas.base import StreamMessage


class ClockTick(StreamMessage):
    """The driver's simulated time; participants run their cycles up to it.

    `published` maps each key the driver publishes on to its last sequence number, so a
    participant can wait until the driver's state of this tick arrived before it runs the
    cycle (the tick travels on another priority queue than the state and may overtake it).
    `quantum`: cycles per tick, the driver runs that many between hand-offs; `lookahead`:
    cycles a message between two different sites is held (added in 1.2; see lockstep).
    `relayed` maps each other participant's epoch (as text) to what its last ack announced,
    so a participant can wait for its peers' samples as well as for the driver's (1.2).
    """

    SCHEMA: ClassVar[str] = "pleura.ClockTick"
    VERSION: ClassVar[str] = "1.2"

    sim_time_ns: int = Field(ge=0)
    period_ns: int = Field(gt=0)
    published: dict[str, int] = Field(default_factory=dict)
    quantum: int = Field(default=1, ge=1)
    lookahead: int = Field(default=1, ge=1)
    relayed: dict[str, dict[str, int]] = Field(default_factory=dict)


class ClockAck(StreamMessage):
    """A participant has finished every cycle up to `sim_time_ns`.

    `published` maps each key the participant publishes on to its last sequence number, so
    the driver can wait until those samples arrived too (Zenoh does not order samples of
    different keys against each other).
    """

    SCHEMA: ClassVar[str] = "pleura.ClockAck"
    VERSION: ClassVar[str] = "1.0"

    site: str
    sim_time_ns: int = Field(ge=0)
    published: dict[str, int] = Field(default_factory=dict)
