"""A scripted device: a slow figure-eight around the robot's pose, for bring-up and demos."""

from __future__ import annotations

import math
from dataclasses import dataclass

from services.leader.device import DeviceReading, Quat, Vec3

PROBE_DOWN_THE_X_AXIS: Quat = (0.7071067811865476, 0.0, 0.7071067811865476, 0.0)
"""TCP z along +x of the base frame (towards the patient standing in front of the robot)."""


@dataclass
class FigureEightDevice:
    """Lissajous 1:2 figure-eight in the y–z plane around `centre`, engaged throughout.

    `align` re-centres it on the robot's TCP (the leader does so on the first state), and
    the pattern starts at its centre, so engaging never jumps."""

    centre: Vec3 = (0.55, 0.0, 0.45)
    amplitude_m: tuple[float, float] = (0.05, 0.03)
    period_s: float = 8.0
    orientation: Quat = PROBE_DOWN_THE_X_AXIS
    name: str = "figure-eight"

    def read(self, t_ns: int) -> DeviceReading:
        if getattr(self, "_t0_ns", None) is None:
            self._t0_ns = t_ns
        phase = 2.0 * math.pi * ((t_ns - self._t0_ns) / 1e9) / self.period_s
        cx, cy, cz = self.centre
        return DeviceReading(
            position=(
                cx,
                cy + self.amplitude_m[0] * math.sin(phase),
                cz + self.amplitude_m[1] * math.sin(2.0 * phase),
            ),
            orientation=self.orientation,
            engaged=True,
        )

    def render(self, wrench: tuple[float, ...], t_ns: int) -> None:
        return None

    def align(self, position: Vec3, orientation: Quat) -> None:
        self.centre = tuple(position)  # type: ignore[assignment]
        self.orientation = tuple(orientation)  # type: ignore[assignment]
        self._t0_ns: int | None = None

    def close(self) -> None:
        return None
