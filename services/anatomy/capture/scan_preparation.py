"""From RGB-D captures to one patient scan in the robot base frame.

Per camera: depth to points, segmentation of the patient, smoothing of the patient's depth
pixels, back to points; then the robust ICP merge onto the first camera and a 1 cm voxel grid
(the paper's downsampling).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas.fit_request import Capture
from services.anatomy.capture.cloud_merge import MergeResult, merge_clouds
from services.anatomy.capture.depth_filter import smooth_depth
from services.anatomy.capture.depth_projection import camera_centre, capture_points
from services.anatomy.capture.segmentation import GeometricPersonSegmenter, PersonSegmenter

MIN_PERSON_POINTS = 2000


class BadCaptures(ValueError):
    """Captures that cannot give a scan: empty, tiny, non-finite, wrong units."""


@dataclass
class Scan:
    points: np.ndarray
    camera_centres: np.ndarray
    merge: MergeResult
    person_points_per_camera: list[int]


def _check_capture(capture: Capture) -> None:
    if capture.depth_m is None and capture.points is None:
        raise BadCaptures(f"{capture.camera_id}: neither depth nor points")
    if capture.depth_m is not None:
        depth = np.asarray(capture.depth_m)
        finite = depth[np.isfinite(depth)]
        if finite.size < 1000:
            raise BadCaptures(f"{capture.camera_id}: depth image is empty or tiny")
        if np.median(finite) > 20.0:
            raise BadCaptures(f"{capture.camera_id}: depth looks like millimetres, not metres")
    if capture.points is not None:
        points = np.asarray(capture.points)
        if not np.isfinite(points).all():
            raise BadCaptures(f"{capture.camera_id}: point cloud holds NaN or inf")
        if len(points) < 1000:
            raise BadCaptures(f"{capture.camera_id}: point cloud is empty or tiny")
        if np.median(np.linalg.norm(points, axis=1)) > 20.0:
            raise BadCaptures(f"{capture.camera_id}: points look like millimetres, not metres")
    extrinsics = np.asarray(capture.extrinsics).reshape(4, 4)
    if not np.allclose(extrinsics[3], [0, 0, 0, 1]) or not np.allclose(
        extrinsics[:3, :3] @ extrinsics[:3, :3].T, np.eye(3), atol=1e-3
    ):
        raise BadCaptures(f"{capture.camera_id}: extrinsics are not a rigid transform")


def person_cloud(
    capture: Capture, segmenter: PersonSegmenter, smooth_radius_px: int = 3
) -> np.ndarray:
    _check_capture(capture)
    points, pixels = capture_points(capture)
    mask = segmenter.segment(points, capture, pixels)
    if capture.depth_m is None or smooth_radius_px <= 0:
        return points[mask]
    h, w = np.asarray(capture.depth_m).shape
    image_mask = np.zeros(h * w, bool)
    image_mask[pixels[mask]] = True
    smoothed = smooth_depth(capture.depth_m, image_mask.reshape(h, w), smooth_radius_px)
    smooth_points, _ = capture_points(capture.model_copy(update={"depth_m": smoothed}))
    return smooth_points


def prepare_scan(
    captures: list[Capture],
    segmenter: PersonSegmenter | None = None,
    voxel_m: float = 0.01,
    smooth_radius_px: int = 3,
) -> Scan:
    if not captures:
        raise BadCaptures("no captures")
    segmenter = segmenter or GeometricPersonSegmenter()
    clouds = [person_cloud(c, segmenter, smooth_radius_px) for c in captures]
    counts = [len(c) for c in clouds]
    if min(counts) < MIN_PERSON_POINTS:
        raise BadCaptures(f"too few patient points per camera: {counts}")
    merge = merge_clouds(clouds, voxel_m)
    return Scan(
        points=merge.points,
        camera_centres=np.stack([camera_centre(c) for c in captures]),
        merge=merge,
        person_points_per_camera=counts,
    )
