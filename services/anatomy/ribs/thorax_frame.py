"""The thorax frame: spine axis from the rig, anterior direction and levels from skin landmarks.

The spine axis is the line through the pelvis and neck joints (the paper uses the pelvis and
neck vertices of SKEL); the anterior direction points from that axis to the jugular notch on
the skin; lateral = axis × anterior points to the patient's left. Every rib quantity is put in
this frame so the rib cage follows the fitted body wherever it stands.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

REFERENCE_JUGULAR_TO_NAVEL_M = 0.366
"""Jugular notch to navel on the skin of Anny's 1.75 m reference male: the rib layer's unit.
Both are skin landmarks on the well-seen front of the trunk, so the scale of the rib layer
does not inherit the fit's uncertainty about leg length and pelvis height."""


@dataclass(frozen=True)
class ThoraxFrame:
    pelvis: np.ndarray
    up: np.ndarray
    anterior: np.ndarray
    left: np.ndarray
    jugular_height_m: float
    """Height of the jugular notch along the spine axis, above the pelvis joint."""
    mid_clavicular_offset_m: dict[str, float]
    """Lateral distance of the mid-clavicular line from the spine axis, per side."""
    scale: float
    """Jugular-to-navel distance over the reference male's: scales the rib layer's lengths."""

    def lateral(self, side: str) -> np.ndarray:
        return self.left if side == "left" else -self.left

    def axis_point(self, height: np.ndarray | float) -> np.ndarray:
        return self.pelvis + np.multiply.outer(np.asarray(height, dtype=float), self.up)

    def height_of(self, points: np.ndarray) -> np.ndarray:
        return (np.asarray(points) - self.pelvis) @ self.up

    def radial_direction(self, azimuth_rad: np.ndarray, side: str) -> np.ndarray:
        """Unit direction perpendicular to the spine axis, azimuth 0 = anterior, toward `side`."""
        az = np.asarray(azimuth_rad, dtype=float)
        return np.multiply.outer(np.cos(az), self.anterior) + np.multiply.outer(
            np.sin(az), self.lateral(side)
        )

    def closest_axis_point(self, points: np.ndarray) -> np.ndarray:
        return self.axis_point(self.height_of(points))

    def as_dict(self) -> dict[str, object]:
        return {
            "pelvis": self.pelvis.tolist(),
            "up": self.up.tolist(),
            "anterior": self.anterior.tolist(),
            "left": self.left.tolist(),
            "jugular_height_m": self.jugular_height_m,
            "mid_clavicular_offset_m": dict(self.mid_clavicular_offset_m),
            "scale": self.scale,
        }


def thorax_frame_from_body(
    joints: dict[str, np.ndarray], jugular_notch: np.ndarray, navel: np.ndarray
) -> ThoraxFrame:
    """Build the frame from rig joints (pelvis 'root', 'neck01', clavicles, upper arms) and
    the skin's jugular notch and navel."""
    pelvis = np.asarray(joints["root"], dtype=float)
    neck = np.asarray(joints["neck01"], dtype=float)
    up = (neck - pelvis) / np.linalg.norm(neck - pelvis)
    to_notch = np.asarray(jugular_notch, dtype=float) - pelvis
    anterior = to_notch - (to_notch @ up) * up
    anterior /= np.linalg.norm(anterior)
    left = np.cross(up, anterior)
    mcl = {}
    for side, tag in (("right", "R"), ("left", "L")):
        middle = 0.5 * (
            np.asarray(joints[f"clavicle.{tag}"]) + np.asarray(joints[f"upperarm01.{tag}"])
        )
        lateral = left if side == "left" else -left
        mcl[side] = float((middle - pelvis) @ lateral)
    return ThoraxFrame(
        pelvis=pelvis,
        up=up,
        anterior=anterior,
        left=left,
        jugular_height_m=float(to_notch @ up),
        mid_clavicular_offset_m=mcl,
        scale=float(
            np.linalg.norm(np.asarray(jugular_notch) - np.asarray(navel))
            / REFERENCE_JUGULAR_TO_NAVEL_M
        ),
    )
