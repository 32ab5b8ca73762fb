"""On-disk captures, model files and the offline commands."""

from __future__ import annotations

import numpy as np

from services.anatomy.capture.capture_io import load_captures, save_captures
from services.anatomy.service import commands
from services.anatomy.service.model_io import load_model, save_model


def test_capture_folder_round_trip(capture, tmp_path):
    for depth_format, tolerance in (("png", 6e-4), ("npy", 1e-7)):
        folder = save_captures(tmp_path / depth_format, capture.captures, depth_format)
        loaded = load_captures(folder)
        for a, b in zip(capture.captures, loaded, strict=True):
            assert a.camera_id == b.camera_id
            assert np.array_equal(a.colour, b.colour)
            valid = np.isfinite(a.depth_m)
            assert np.array_equal(valid, np.isfinite(b.depth_m))
            assert np.abs(a.depth_m[valid] - b.depth_m[valid]).max() <= tolerance
            assert np.allclose(a.extrinsics, b.extrinsics) and np.allclose(
                a.intrinsics, b.intrinsics
            )


def test_model_file_round_trip(fitted, tmp_path):
    path = save_model(fitted.model, tmp_path / "model.npz")
    loaded = load_model(path)
    assert loaded.model_id == fitted.model.model_id
    assert np.array_equal(loaded.skin_faces, fitted.model.skin_faces)
    assert np.allclose(loaded.tubes[3].vertices, fitted.model.tubes[3].vertices)
    assert loaded.exam_points == fitted.model.exam_points
    assert loaded.fit_metrics == fitted.model.fit_metrics


def test_synth_fit_show(tmp_path, body_model):
    out = commands.synth("cmdtest", 11, tmp_path / "subject")
    truth = out / "ground_truth"
    for name in ("skin.obj", "ribs.obj", "skin.ply", "ribs.ply", "subject.json", "anatomy.npz"):
        assert (truth / name).exists()
    model = commands.fit(out, tmp_path / "model.npz", progress=False, iteration_scale=0.3)
    assert model.subject_id == "cmdtest" and len(model.exam_points) == 4
    png = commands.show(tmp_path / "model.npz", tmp_path / "model.png")
    assert png.stat().st_size > 10_000


def test_default_patient_is_deterministic(body_model):
    from services.anatomy.synthetic.default_patient import default_subject

    a = default_subject(body_model)
    b = default_subject(body_model)
    assert np.array_equal(a.skin_vertices, b.skin_vertices)
    assert a.spec == b.spec
