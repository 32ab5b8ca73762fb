"""The browser GUI's operator input: its 6-DoF gizmo pose and clutch, for the browser device.

A person without a haptic device drives the reference from the GUI; the leader's
BrowserDevice reads the newest of these in its 1 kHz `read` (the GUI sends ~30 Hz).
"""

from __future__ import annotations

from typing import ClassVar

from pydantic import Field

from schemas.base import Quat, StreamMessage, Vec3


class GuiInput(StreamMessage):
    """Gizmo pose in the robot base frame; `clutch` engaged = the gizmo drives the probe."""

    SCHEMA: ClassVar[str] = "pleura.GuiInput"
    VERSION: ClassVar[str] = "1.0"

    position: Vec3
    orientation: Quat
    clutch: bool = False
    buttons: int = Field(default=0, ge=0)
