"""The staged body fit and the model it leads to."""

from __future__ import annotations

import numpy as np
import torch

from schemas.anatomy_model import AnatomyModel
from services.anatomy.fit.chamfer import nearest_dense, nearest_kdtree
from services.anatomy.fit.fit_evaluation import evaluate_fit
from services.anatomy.ribs.intercostal_gap import REQUIRED_GAP_M
from services.anatomy.ribs.model_builder import exam_point_gaps


def test_each_stage_lowers_the_chamfer_distance(fitted):
    stages = fitted.body_fit.stages
    assert [s.name for s in stages] == [
        "translation",
        "rotation",
        "translation+rotation",
        "pose",
        "shape",
        "refine",
    ]
    for stage in stages:
        assert stage.chamfer_end_mm < stage.chamfer_start_mm, stage
    assert stages[-1].chamfer_end_mm < 0.7 * stages[0].chamfer_start_mm


def test_kdtree_neighbours_equal_exhaustive_search(rng):
    scan = rng.normal(size=(3000, 3)).astype(np.float32)
    skin = rng.normal(size=(2000, 3)).astype(np.float32)
    _, fast = nearest_kdtree(scan, skin)
    dense = nearest_dense(torch.as_tensor(scan), torch.as_tensor(skin)).numpy()
    assert (fast == dense).mean() > 0.999


def test_fitted_model_is_close_to_the_truth(fitted, subject):
    errors = evaluate_fit(subject.geometry, fitted.geometry)
    assert errors["skin_err_mm_mean"] < 10.0
    assert errors["rib_err_mm"] < 20.0
    assert errors["nd_err_cm"] < 4.0


def test_free_gap_at_every_exam_point(fitted):
    gaps = exam_point_gaps(fitted.geometry)
    assert len(gaps) == 4
    for name, gap in gaps.items():
        assert gap >= REQUIRED_GAP_M, (name, gap)
    assert fitted.model.fit_metrics["gap_min_m"] >= REQUIRED_GAP_M


def test_model_is_a_valid_wire_message_in_the_robot_base_frame(fitted):
    model = fitted.model
    assert isinstance(model, AnatomyModel)
    assert model.frame_id == "robot_base"
    AnatomyModel.model_validate(model.model_dump())
    assert len(model.tubes) == 10 and {t.rib for t in model.tubes} == {1, 2, 3, 4, 5}
    assert [p.name for p in model.exam_points] == [
        "right_ics2_mcl",
        "right_ics4_mcl",
        "left_ics2_mcl",
        "left_ics4_mcl",
    ]
    assert {"total_s", "body_fit_s", "scan_s"} <= set(model.timings_s)
    # the chest faces the robot: in front of it, where the room puts the patient
    from services.anatomy.capture.patient_placement import CHEST_X_M

    for point in model.exam_points:
        assert CHEST_X_M - 0.15 < point.position[0] < CHEST_X_M + 0.15
        assert np.isclose(np.linalg.norm(point.normal), 1.0, atol=1e-6)
        assert point.normal[0] > 0.3  # into the body, away from the robot


def test_face_normals_point_out_of_the_body(fitted):
    model = fitted.model
    vertices = np.asarray(model.skin_vertices, float)
    faces = np.asarray(model.skin_faces)
    centroids = vertices[faces].mean(1)
    frame = fitted.geometry.frame
    trunk = fitted.geometry.skin.faces.shape[0] == faces.shape[0]
    assert trunk
    radial = centroids - frame.closest_axis_point(centroids)
    torso = np.linalg.norm(radial, axis=1) < 0.2
    height = frame.height_of(centroids)
    torso &= (height > 0.1) & (height < frame.jugular_height_m - 0.05)
    normals = np.asarray(model.skin_face_normals)
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-4)
    assert ((normals[torso] * radial[torso]).sum(1) > 0).mean() > 0.97
