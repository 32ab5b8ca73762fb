"""Where the probe may go: the workspace box and the home pose, in the robot base frame.

The default set-up has the patient standing at +x, chest about 0.95 m in front of the robot
base; the probe points along +x (tool z into the chest) with its image lateral axis (tool
x) along the patient's left–right (base y).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PROBE_FACING_PATIENT = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
"""Tool axes (columns) in the base frame: x = +y_base, y = +z_base, z = +x_base."""

HOME_POSITION = np.array([0.85, 0.0, 0.40])
"""TCP 10 cm in front of the default chest, at the chest centre height."""

HOME_JOINT_GUESS = np.array([0.0, 0.7, 0.0, -1.4, 0.0, 0.6, 0.0])
"""Elbow-up seed for the home IK."""


@dataclass(frozen=True)
class WorkspaceBox:
    """Axis-aligned box (base frame) the reference is clamped to."""

    lower: tuple[float, float, float] = (0.45, -0.35, 0.0)
    upper: tuple[float, float, float] = (1.10, 0.35, 0.80)

    def clamp(self, position: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(position, self.lower), self.upper)

    def contains(self, position: np.ndarray) -> bool:
        x, y, z = position
        (lx, ly, lz), (ux, uy, uz) = self.lower, self.upper
        return lx <= x <= ux and ly <= y <= uy and lz <= z <= uz
