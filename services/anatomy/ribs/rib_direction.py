"""The rib-direction field on the skin: the ideal probe frame's x axis, one consistent sign.

The probe's lateral axis should lie along the ribs (the image plane then cuts the intercostal
space lengthwise). Near a rib the field follows that rib's centre-line tangent; away from the
ribs it relaxes to the circumferential direction around the spine axis, which turns smoothly
around the torso. Every rib tangent is first signed to agree with the circumferential
direction, so neighbouring faces never flip sign (the field only degenerates where the skin
normal is parallel to the spine axis: shoulders' tops, soles, head).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from services.anatomy.ribs.rib_projection import ProjectedRib
from services.anatomy.ribs.thorax_frame import ThoraxFrame

RIB_INFLUENCE_M = 0.03


def circumferential_direction(points: np.ndarray, frame: ThoraxFrame) -> np.ndarray:
    """up × radial: around the spine axis, toward the patient's left on the anterior chest."""
    radial = points - frame.closest_axis_point(points)
    direction = np.cross(frame.up, radial)
    return direction / np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-12)


def rib_direction_field(
    face_centroids: np.ndarray,
    face_normals: np.ndarray,
    projected: list[ProjectedRib],
    frame: ThoraxFrame,
) -> np.ndarray:
    """Unit tangent per face, rib-aligned near the ribs, sign-consistent everywhere."""
    base = circumferential_direction(face_centroids, frame)
    if projected:
        line_points = np.vstack([p.centre_line for p in projected])
        tangents = np.vstack([np.gradient(p.centre_line, axis=0) for p in projected])
        tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
        signs = np.sign((tangents * circumferential_direction(line_points, frame)).sum(1))
        tangents *= np.where(signs == 0, 1.0, signs)[:, None]
        distance, nearest = cKDTree(line_points).query(face_centroids)
        weight = np.exp(-((distance / RIB_INFLUENCE_M) ** 2))[:, None]
        base = (1.0 - weight) * base + weight * tangents[nearest]
    tangent = base - (base * face_normals).sum(1, keepdims=True) * face_normals
    length = np.linalg.norm(tangent, axis=1, keepdims=True)
    fallback = np.cross(face_normals, frame.up)
    fallback /= np.maximum(np.linalg.norm(fallback, axis=1, keepdims=True), 1e-12)
    degenerate = (length[:, 0] < 1e-6) | ~np.isfinite(length[:, 0])
    tangent[degenerate] = fallback[degenerate]
    length[degenerate] = 1.0
    result = tangent / length
    bad = ~np.isfinite(result).all(axis=1)
    result[bad] = frame.left
    return result
