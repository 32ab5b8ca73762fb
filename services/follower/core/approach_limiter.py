"""Slows the reference down as the probe nears the skin, so contact transients stay small.

Impact force scales with the approach speed (the tissue's effective mass and damping meet
the probe's momentum), and the impedance loop only caps the *quasi-static* force. Far from
the skin the reference may move at `free_speed`; within `slow_distance` its component
*into* the skin ramps down linearly to `contact_speed` at the surface (and stays there in
contact). Sliding along the skin and moving away are never slowed beyond `free_speed`.
The distance (and, where known, the outward skin normal) is an input: the simulation
passes its ground truth, a real site the fitted anatomy model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from services.geometry.so3 import Quat, step_toward


@dataclass(frozen=True)
class ApproachLimits:
    free_speed: float = 0.16
    """m/s, reference speed away from the skin (0.16 mm per cycle, as the authors' code)."""
    contact_speed: float = 0.02
    """m/s, approach speed (into the skin) at and below the surface."""
    slow_distance: float = 0.05
    """m: within 5 cm of the skin the approach speed ramps down (as the authors' code)."""
    angular_speed: float = 1.0
    """rad/s."""


class ApproachLimiter:
    """Rate limiter on the reference pose, state = the last limited reference."""

    def __init__(
        self,
        position: np.ndarray,
        orientation: Quat,
        limits: ApproachLimits | None = None,
        period_s: float = 0.001,
    ) -> None:
        self.limits = limits or ApproachLimits()
        self.period_s = period_s
        self.position = np.array(position, dtype=float)
        self.orientation = tuple(orientation)

    def reset(self, position: np.ndarray, orientation: Quat) -> None:
        self.position = np.array(position, dtype=float)
        self.orientation = tuple(orientation)

    def approach_speed(self, skin_distance: float) -> float:
        lim = self.limits
        ramp = min(max(skin_distance / lim.slow_distance, 0.0), 1.0)
        return lim.contact_speed + (lim.free_speed - lim.contact_speed) * ramp

    def step(
        self,
        target_position: Sequence[float],
        target_orientation: Quat,
        skin_distance: float,
        skin_normal: np.ndarray | None = None,
    ) -> tuple[np.ndarray, Quat]:
        """One period toward the target; returns the limited (position, orientation)."""
        lim, dt = self.limits, self.period_s
        px, py, pz = self.position.tolist()
        dx, dy, dz = (
            float(target_position[0]) - px,
            float(target_position[1]) - py,
            float(target_position[2]) - pz,
        )
        approach_step = self.approach_speed(skin_distance) * dt
        if skin_normal is None:
            max_norm = approach_step
        else:
            if isinstance(skin_normal, np.ndarray):
                nx, ny, nz = skin_normal.tolist()  # ~10× cheaper than iterating the array
            else:
                nx, ny, nz = (float(v) for v in skin_normal)
            inward = -(dx * nx + dy * ny + dz * nz)  # > 0: toward the skin
            if inward > approach_step:
                excess = inward - approach_step
                dx, dy, dz = dx + excess * nx, dy + excess * ny, dz + excess * nz
            max_norm = lim.free_speed * dt
        norm = math.sqrt(dx * dx + dy * dy + dz * dz)
        k = 1.0 if norm <= max_norm else max_norm / norm
        self.position = np.array([px + k * dx, py + k * dy, pz + k * dz])
        self.orientation, _ = step_toward(
            self.orientation, target_orientation, lim.angular_speed * dt
        )
        return self.position, self.orientation
