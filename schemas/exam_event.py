"""Exam and safety events: point started, valid acquisition, failure, VF on/off, safety."""

from __future__ import annotations

from typing import ClassVar

from pydantic import Field

from schemas.base import FiniteFloat, StreamMessage


class ExamEvent(StreamMessage):
    """`kind` is a dotted name, e.g. "exam.point_started", "safety.hold", "vf.on"."""

    SCHEMA: ClassVar[str] = "pleura.ExamEvent"
    VERSION: ClassVar[str] = "1.0"

    site: str
    kind: str
    point: str | None = None
    detail: str = ""
    values: dict[str, FiniteFloat] = Field(default_factory=dict)
