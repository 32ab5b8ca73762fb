"""Segmentation, depth smoothing and the robust ICP merge on a synthetic subject."""

from __future__ import annotations

import numpy as np
import pytest

from services.anatomy.capture.cloud_merge import merge_clouds
from services.anatomy.capture.depth_projection import capture_points
from services.anatomy.capture.scan_preparation import BadCaptures, person_cloud, prepare_scan
from services.anatomy.capture.segmentation import GeometricPersonSegmenter, NoPersonFound
from services.geometry import so3


def test_segmentation_keeps_the_person_and_drops_the_background(capture):
    segmenter = GeometricPersonSegmenter()
    for cap, truth in zip(capture.captures, capture.person_masks, strict=True):
        points, pixels = capture_points(cap)
        mask = segmenter.segment(points, cap, pixels)
        is_person = truth.ravel()[pixels]
        recall = (mask & is_person).sum() / is_person.sum()
        precision = (mask & is_person).sum() / mask.sum()
        assert recall > 0.98 and precision > 0.98, (recall, precision)
        assert (~is_person).sum() > 5 * is_person.sum()  # the background was there to drop


def test_segmentation_refuses_a_scene_without_person():
    rng = np.random.default_rng(1)
    floor = np.column_stack(
        [rng.uniform(0, 2, 20000), rng.uniform(-1, 1, 20000), np.full(20000, -1.0)]
    )
    with pytest.raises(NoPersonFound):
        GeometricPersonSegmenter().segment(floor)


def _chest_residual_mm(transform: np.ndarray, points: np.ndarray) -> float:
    moved = points @ transform[:3, :3].T + transform[:3, 3]
    return float(1000 * np.linalg.norm(moved - points, axis=1).mean())


def test_icp_recovers_an_injected_extrinsic_error(capture, subject):
    segmenter = GeometricPersonSegmenter()
    cap0, cap1 = capture.captures
    reference = person_cloud(cap0, segmenter)
    # camera 1 with its true pose: inject a known 2 cm / 1° error and let ICP find it
    true1 = capture.true_extrinsics[1]
    shared = np.asarray(cap0.extrinsics).reshape(4, 4) @ np.linalg.inv(capture.true_extrinsics[0])
    clean = cap1.model_copy(update={"extrinsics": (shared @ true1).ravel().tolist()})
    injected = np.eye(4)
    injected[:3, :3] = so3.to_matrix_array(so3.exp(np.radians(1.0) * np.array([0.3, 0.9, 0.3])))
    injected[:3, 3] = [0.012, -0.014, 0.008]
    moved = clean.model_copy(update={"extrinsics": (injected @ shared @ true1).ravel().tolist()})
    merge = merge_clouds([reference, person_cloud(moved, segmenter)])
    torso = subject.skin_vertices[::40]
    before = _chest_residual_mm(np.linalg.inv(injected), torso)
    residual = merge.corrections[1] @ injected
    after = _chest_residual_mm(residual, torso)
    angle = np.degrees(np.linalg.norm(so3.matrix_log(residual[:3, :3].ravel().tolist())))
    assert before > 15.0
    assert after < 8.0 and after < before / 3, (before, after)
    assert angle < 0.5


def test_scan_is_dense_enough_and_in_metres(scan):
    assert len(scan.points) > 5000
    extent = np.ptp(scan.points, axis=0)
    assert 0.9 < extent[2] < 2.2 and extent[1] > 1.2  # a standing person in T-pose


def test_bad_captures_are_refused(capture):
    cap = capture.captures[0]
    with pytest.raises(BadCaptures, match="millimetres"):
        prepare_scan([cap.model_copy(update={"depth_m": cap.depth_m * 1000})])
    with pytest.raises(BadCaptures, match="empty or tiny"):
        prepare_scan([cap.model_copy(update={"depth_m": np.full_like(cap.depth_m, np.nan)})])
    with pytest.raises(BadCaptures, match="NaN"):
        bad = np.zeros((5000, 3), np.float32)
        bad[0] = np.nan
        prepare_scan([cap.model_copy(update={"depth_m": None, "points": bad})])
    with pytest.raises(BadCaptures):
        prepare_scan([])
