"""Where the two tripod cameras stand and what they look at, and their pose and intrinsics.

Pure geometry, no MuJoCo: a view is MuJoCo's free-camera parameters (look-at point,
distance, azimuth, elevation), and from it the pose in the robot base frame (OpenCV axes) and
the pinhole K that a CameraFrame carries, so a consumer can project the model into the image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DISTANCE_M = 1.75
"""Like the anatomy site's capture tripods: 1.5–2 m from the patient."""
AZIMUTH_DEG = 35.0
"""Each camera this far off the robot–patient axis, one on each side of the robot."""
ELEVATION_DEG = -12.0
"""Slightly from above, like a tripod at head height looking at the chest."""
TOWARD_ROBOT_M = 0.15
"""The look-at point sits this far in front of the chest, so the probe stays in view."""


@dataclass(frozen=True)
class TripodView:
    name: str
    lookat: tuple[float, float, float]
    distance: float
    azimuth_deg: float
    elevation_deg: float

    def forward(self) -> np.ndarray:
        az, el = math.radians(self.azimuth_deg), math.radians(self.elevation_deg)
        return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])

    def position(self) -> np.ndarray:
        """MuJoCo's free camera: it sits `distance` behind the look-at point."""
        return np.asarray(self.lookat, float) - self.distance * self.forward()

    def rotation(self) -> np.ndarray:
        """Camera-to-base rotation, columns = OpenCV axes (x right, y down, z forward)."""
        z = self.forward()
        x = np.cross(z, (0.0, 0.0, 1.0))
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        return np.column_stack([x, y, z])


def tripod_views(chest: np.ndarray, toward_robot: np.ndarray) -> list[TripodView]:
    """Two views of the chest from the robot's side, left and right of the robot.

    `toward_robot` is the unit vector from the patient to the robot (the skin's outward
    normal); the cameras' azimuths are taken about world z from the direction opposite it.
    """
    toward = np.asarray(toward_robot, float)
    lookat = np.asarray(chest, float) + TOWARD_ROBOT_M * toward
    facing = math.degrees(math.atan2(-toward[1], -toward[0]))  # the cameras look this way
    return [
        TripodView(
            f"tripod{i}",
            tuple(float(v) for v in lookat),
            DISTANCE_M,
            facing + side * AZIMUTH_DEG,
            ELEVATION_DEG,
        )
        for i, side in enumerate((1.0, -1.0))
    ]


def intrinsics(width: int, height: int, fovy_deg: float) -> list[float]:
    """Row-major K of a renderer with vertical field of view `fovy_deg` (square pixels)."""
    f = 0.5 * height / math.tan(math.radians(fovy_deg) / 2.0)
    return [f, 0.0, width / 2.0, 0.0, f, height / 2.0, 0.0, 0.0, 1.0]
