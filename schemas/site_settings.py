"""A site's parameters, software version and seed, for late joiners and recordings."""

from __future__ import annotations

from typing import Any, ClassVar

from pydantic import Field

from schemas.base import StreamMessage


class SiteSettings(StreamMessage):
    SCHEMA: ClassVar[str] = "pleura.SiteSettings"
    VERSION: ClassVar[str] = "1.0"
    HAS_BULK: ClassVar[bool] = True

    site: str
    session: str
    software_version: str
    seed: int = 0
    clock: str = "wall"
    parameters: dict[str, Any] = Field(default_factory=dict)
