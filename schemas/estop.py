"""Emergency stop: engaged stops motion at once on the follower."""

from __future__ import annotations

from typing import ClassVar

from schemas.base import StreamMessage


class EStop(StreamMessage):
    SCHEMA: ClassVar[str] = "pleura.EStop"
    VERSION: ClassVar[str] = "1.0"

    engaged: bool = True
    source: str = ""
    reason: str = ""
