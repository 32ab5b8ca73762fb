"""Virtual fixtures on or off at run time (the paper's baseline is VF off)."""

from __future__ import annotations

from typing import ClassVar

from schemas.base import StreamMessage


class VFSwitch(StreamMessage):
    SCHEMA: ClassVar[str] = "pleura.VFSwitch"
    VERSION: ClassVar[str] = "1.0"

    enabled: bool
    source: str = ""
