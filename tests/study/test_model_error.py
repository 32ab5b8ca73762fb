"""The model-error knobs on a small hand-made model."""

from __future__ import annotations

import numpy as np
import pytest

from schemas.anatomy_model import AnatomyModel, ExamPoint, RibTube
from services.study.model_error import apply_model_error


def _model() -> AnatomyModel:
    centre = np.stack([np.linspace(0, 0.1, 5), np.zeros(5), np.full(5, 0.3)], 1)
    ring = np.array([[0, 0.01, 0], [0, -0.01, 0], [0, 0, 0.006], [0, 0, -0.006]])
    vertices = (centre[:, None, :] + ring[None]).reshape(-1, 3)
    faces = np.array([[0, 1, 2], [1, 2, 3]])
    tube = RibTube(
        rib=2, side="right", vertices=vertices, faces=faces, centre_line=centre,
        mean_border_distance_m=0.0067, major_axis_m=0.02, minor_axis_m=0.0133,
    )  # fmt: skip
    point = ExamPoint(
        name="right_ics2_mcl", side="right", intercostal_space=2,
        position=(0.05, 0.0, 0.31), normal=(1.0, 0.0, 0.0), rib_direction=(0.0, 1.0, 0.0),
    )  # fmt: skip
    return AnatomyModel(
        seq=0, send_time_ns=0, epoch=1, model_id="m", subject_id="s",
        skin_vertices=np.zeros((3, 3)), skin_faces=np.array([[0, 1, 2]]),
        skin_face_normals=np.array([[1.0, 0, 0]]), rib_direction=np.array([[0, 1.0, 0]]),
        tubes=[tube], exam_points=[point], parameters={"tube_lambda": 3.0},
    )  # fmt: skip


def test_rib_offset_moves_tubes_and_points_not_the_skin():
    m = _model()
    out = apply_model_error(m, rib_offset_mm=5.0)
    dz = np.asarray(out.tubes[0].vertices) - np.asarray(m.tubes[0].vertices)
    assert np.allclose(dz, [0, 0, 0.005])
    assert out.exam_points[0].position[2] == pytest.approx(0.315)
    assert np.array_equal(out.skin_vertices, m.skin_vertices)
    assert out.model_id != m.model_id and "rib+5mm" in out.model_id


def test_lambda_rescales_the_cross_section_about_the_centre_line():
    m = _model()
    out = apply_model_error(m, lam=1.5)
    v, c = np.asarray(out.tubes[0].vertices), np.asarray(m.tubes[0].centre_line)
    radii = np.abs(v.reshape(5, 4, 3) - c[:, None, :]).max(axis=(0, 2))
    assert radii.max() == pytest.approx(0.005)  # half of 0.01
    assert out.tubes[0].major_axis_m == pytest.approx(0.01)
    assert out.parameters["tube_lambda"] == 1.5


def test_no_knobs_serve_the_model_as_fitted():
    m = _model()
    assert apply_model_error(m) is m
