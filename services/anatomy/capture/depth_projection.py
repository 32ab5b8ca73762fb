"""Captures to point clouds in the robot base frame (depth images or camera-frame points)."""

from __future__ import annotations

import numpy as np

from schemas.fit_request import Capture

MIN_RANGE_M = 0.2
MAX_RANGE_M = 6.0


def capture_points(capture: Capture, stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Base-frame points and the flat pixel index of each (−1 for camera-frame point input)."""
    extrinsics = np.asarray(capture.extrinsics, dtype=np.float64).reshape(4, 4)
    if capture.depth_m is not None:
        k = np.asarray(capture.intrinsics, dtype=np.float64).reshape(3, 3)
        depth = np.asarray(capture.depth_m, dtype=np.float64)
        h, w = depth.shape
        v, u = np.mgrid[0:h:stride, 0:w:stride]
        z = depth[v, u]
        valid = np.isfinite(z) & (z > MIN_RANGE_M) & (z < MAX_RANGE_M)
        u, v, z = u[valid], v[valid], z[valid]
        cam = np.stack([(u - k[0, 2]) / k[0, 0] * z, (v - k[1, 2]) / k[1, 1] * z, z], axis=1)
        pixels = v * w + u
    elif capture.points is not None:
        cam = np.asarray(capture.points, dtype=np.float64)
        cam = cam[np.isfinite(cam).all(axis=1)]
        pixels = np.full(len(cam), -1)
    else:
        raise ValueError(f"capture {capture.camera_id} has neither depth nor points")
    return cam @ extrinsics[:3, :3].T + extrinsics[:3, 3], pixels


def camera_centre(capture: Capture) -> np.ndarray:
    return np.asarray(capture.extrinsics, dtype=np.float64).reshape(4, 4)[:3, 3]
