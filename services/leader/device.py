"""The leader device interface: pose and buttons in, wrench out, at 1 kHz.

One module per device kind (scripted, virtual operator, replay, browser, a real haptic
device): each implements `LeaderDevice`. A real haptic device driver reads its pose and
buttons in `read` and commands its motors in `render`; nothing else in the leader changes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from services.geometry.so3 import Quat, Vec3

Wrench = tuple[float, ...]


@dataclass(frozen=True)
class DeviceReading:
    """Reference TCP pose in the robot base frame (after workspace mapping) and buttons."""

    position: Vec3
    orientation: Quat
    engaged: bool
    buttons: int = 0
    gripper: float = 0.0
    """The gripper's opening on devices that have one (an omega.7's), else 0."""


class LeaderDevice(Protocol):
    name: str

    def read(self, t_ns: int) -> DeviceReading:
        """The device state at time `t_ns` of the site's clock."""
        ...

    def render(self, wrench: tuple[float, ...], t_ns: int) -> None:
        """Apply a wrench (force N, torque N·m, base frame) to the operator's hand."""
        ...

    def align(self, position: Vec3, orientation: Quat) -> None:
        """Index the device on the robot's current TCP pose (first contact, clutch), so
        that engaging never asks the robot to jump."""
        ...

    def close(self) -> None: ...


@runtime_checkable
class FollowerObserver(Protocol):
    """Optional: a device that also looks at the follower (the virtual operator does: it
    presses to a contact force and reads the image). The site calls `observe_state` with each
    FollowerState it receives and `observe_ultrasound` with each UltrasoundFrame."""

    def observe_state(self, tcp_position: Vec3, tcp_orientation: Quat, wrench: Wrench) -> None: ...

    def observe_ultrasound(self, frame: Any) -> None: ...
