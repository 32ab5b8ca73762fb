"""Smoothing of the patient's depth pixels before they become the scan.

Consumer stereo cameras give about 1 % of range of depth noise per pixel; left as is, the two
cameras' noisy shells of the same skin interpenetrate and both the ICP merge and the fit chase
the noise. Once segmentation has found the patient's pixels, a normalised box filter over those
pixels only (the background never bleeds in) averages the noise down by the window size.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import uniform_filter

DEFAULT_RADIUS_PX = 3


def smooth_depth(
    depth_m: np.ndarray, mask: np.ndarray | None = None, radius_px: int = DEFAULT_RADIUS_PX
) -> np.ndarray:
    """Mean depth over the (2r+1)² window of valid pixels inside `mask`; NaN outside."""
    depth = np.asarray(depth_m, dtype=np.float64)
    valid = np.isfinite(depth) & (depth > 0)
    if mask is not None:
        valid &= np.asarray(mask, bool)
    size = 2 * radius_px + 1
    total = uniform_filter(np.where(valid, depth, 0.0), size=size, mode="constant")
    weight = uniform_filter(valid.astype(np.float64), size=size, mode="constant")
    out = np.where(valid & (weight > 0), total / np.maximum(weight, 1e-12), np.nan)
    return out.astype(np.float32)
