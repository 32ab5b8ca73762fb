"""The top-down view: looking down the reference probe's z (onto the skin) with the image's
up along the reference's x, so the screen's axes are the reference frame's, as in the paper."""

from __future__ import annotations

import numpy as np

from services.geometry import so3

DISTANCE_M = 0.35


def top_down_camera(
    position, wxyz, distance: float = DISTANCE_M
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(camera position, look-at point, up direction) in the base frame."""
    rotation = so3.to_matrix_array(wxyz)
    p = np.asarray(position, float)
    z, x = rotation[:, 2], rotation[:, 0]
    return p - distance * z, p, x
