"""Where each scan line of the probe meets the ground truth: skin, first bone, pleura.

Pure geometry in the rest (undeformed) subject: every line starts on the probe face at its
lateral offset along TCP x and runs along TCP z into the patient. Rays are cast from a
standoff behind the face, so a face pressed into the rest skin (the follower's skin gives on a
spring) still finds the skin in front of it. Depths of the rib and the pleura are given below
the skin along the line, which is what tissue compression scales.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.ultrasound.ground_truth_scene import GroundTruthScene
from services.ultrasound.linear_array import LinearArray

STANDOFF_M = 0.03
"""Rays start this far behind the face: deeper than any plausible indentation."""


@dataclass(frozen=True)
class ScanLines:
    """Per scan line (arrays of the array's line count), rest geometry."""

    lateral_m: np.ndarray
    gap_m: np.ndarray
    """Distance from the face to the skin along the line: > 0 an air (or gel) gap, < 0 the
    face is pressed into the rest skin; inf where the line misses the body."""
    rib_depth_m: np.ndarray
    """Depth below the skin of the first rib (or sternum) surface; inf: no bone on the line."""
    pleura_depth_m: np.ndarray
    """Depth below the skin of the pleura; inf: no pleura on the line."""
    pleura_incidence_rad: np.ndarray
    """Angle between the line and the pleura's normal (0: normal incidence)."""
    axis: np.ndarray
    """The probe axis (TCP z) in the base frame."""


def cast_scan_lines(
    scene: GroundTruthScene,
    array: LinearArray,
    position: np.ndarray,
    rotation: np.ndarray,
) -> ScanLines:
    """The scan lines of a probe whose face centre is at `position` with TCP axes `rotation`
    (columns x, y, z in the base frame)."""
    position = np.asarray(position, float)
    rotation = np.asarray(rotation, float)
    lateral = array.lateral_m
    x_axis, z_axis = rotation[:, 0], rotation[:, 2]
    origins = position + np.outer(lateral, x_axis) - STANDOFF_M * z_axis
    skin, ribs, pleura = scene.cast(origins, z_axis)
    reach = STANDOFF_M + array.depth_m * 2.0  # beyond: out of any image
    t_skin = np.where(skin.t < reach, skin.t, np.inf)
    gap = t_skin - STANDOFF_M
    with np.errstate(invalid="ignore"):
        rib = np.where(ribs.t < reach, np.maximum(ribs.t - t_skin, 0.0), np.inf)
        pl = np.where((pleura.t < reach) & (pleura.t >= t_skin), pleura.t - t_skin, np.inf)
    cos = np.abs(pleura.normal @ z_axis)
    incidence = np.where(np.isfinite(pl), np.arccos(np.clip(cos, 0.0, 1.0)), np.pi / 2)
    rib = np.where(np.isfinite(t_skin), rib, np.inf)
    return ScanLines(lateral, gap, rib, pl, incidence, z_axis)
