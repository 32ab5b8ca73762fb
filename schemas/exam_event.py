"""Exam and safety events: point started, valid acquisition, failure, VF on/off, safety."""

from __future__ import annotations

from typing import ClassVar

from pydantic import Field

from schemas.base import FiniteFloat, StreamMessage


class ExamEvent(StreamMessage):
    """`kind` is a dotted name, e.g. "exam.point_started", "safety.hold", "vf.on".

    `sim_time_ns`: when it happened in simulated time, on the lockstep clock only (1.1).
    """

    SCHEMA: ClassVar[str] = "pleura.ExamEvent"
    VERSION: ClassVar[str] = "1.1"
    SIM_TIMED: ClassVar[bool] = True

    site: str
    kind: str
    point: str | None = None
    detail: str = ""
    values: dict[str, FiniteFloat] = Field(default_factory=dict)
    sim_time_ns: int | None = None
