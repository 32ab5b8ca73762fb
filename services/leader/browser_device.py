"""The browser device: the GUI's 6-DoF gizmo drives the reference, with a clutch.

A person without a haptic device runs an exam from the web GUI: the GUI publishes its
gizmo pose and clutch (GuiInput, ~30 Hz) and this device reads the newest in `read`.
Like a haptic device's clutch, motion is relative: on engaging, the gizmo's pose and the
probe's measured pose are taken as anchors, and the reference is the probe's anchor moved by
the gizmo's motion since (translation added, rotation composed in the base frame), so
engaging never asks the robot to jump wherever the gizmo happens to be. Released, or when the
GUI goes quiet for `stale_s`, the device disengages. No force reaches a browser: `render`
does nothing (the GUI shows the force instead).
"""

from __future__ import annotations

from typing import Any

from schemas import GuiInput
from services.geometry import so3
from services.leader.device import DeviceReading, Quat, Vec3

STALE_S = 1.0
"""The GUI sends ~30 Hz: a second without input (a closed tab, a stalled browser) releases
the clutch."""


class BrowserDevice:
    """Implements `LeaderDevice` and `FollowerObserver` (it needs the measured TCP)."""

    name = "browser"

    def __init__(self, inputs: Any, stale_s: float = STALE_S, clock_ns=None) -> None:
        """`inputs`: anything with `latest()` returning a Received[GuiInput] or None (the
        site's `subscribe_latest(keys.leader_gui_input, GuiInput)`)."""
        import time

        self.inputs = inputs
        self.stale_ns = int(stale_s * 1e9)
        self._now_ns = clock_ns or time.monotonic_ns
        self._tcp: tuple[Vec3, Quat] | None = None
        self._hold: tuple[Vec3, Quat] | None = None
        self._anchor: tuple[Vec3, Quat, Vec3, Quat] | None = None
        self.engagements = 0

    # FollowerObserver ---------------------------------------------------------------------
    def observe_state(self, tcp_position, tcp_orientation, wrench) -> None:
        self._tcp = (tuple(tcp_position), tuple(tcp_orientation))

    def observe_ultrasound(self, frame: Any) -> None:
        return None

    # LeaderDevice -------------------------------------------------------------------------
    def align(self, position: Vec3, orientation: Quat) -> None:
        self._tcp = (tuple(position), tuple(orientation))
        self._hold = self._tcp
        self._anchor = None  # re-anchor on the next engaged read

    def read(self, t_ns: int) -> DeviceReading:
        received = self.inputs.latest()
        message: GuiInput | None = None if received is None else received.message
        fresh = received is not None and self._now_ns() - received.recv_ns <= self.stale_ns
        clutch = bool(message is not None and message.clutch and fresh)
        if clutch and self._anchor is None and self._tcp is not None:
            tcp_p, tcp_q = self._tcp
            self._anchor = (tuple(message.position), tuple(message.orientation), tcp_p, tcp_q)
            self.engagements += 1
        if not clutch:
            self._anchor = None
        if self._anchor is not None:
            g0p, g0q, t0p, t0q = self._anchor
            gp, gq = message.position, message.orientation
            position = tuple(t + g - g0 for t, g, g0 in zip(t0p, gp, g0p, strict=True))
            rotation = so3.compose(gq, so3.inverse(g0q))
            orientation = so3.unit(so3.compose(rotation, t0q))
            self._hold = (position, orientation)
            return DeviceReading(position, orientation, engaged=True, buttons=message.buttons)
        hold = self._hold or self._tcp
        if hold is None:
            return DeviceReading((0.0, 0.0, 0.0), so3.IDENTITY, engaged=False)
        return DeviceReading(hold[0], hold[1], engaged=False)

    def render(self, wrench: tuple[float, ...], t_ns: int) -> None:
        return None

    def close(self) -> None:
        return None
