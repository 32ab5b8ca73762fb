"""Model files and the offline commands (synth, fit, show)."""

from __future__ import annotations

import numpy as np

from services.anatomy.service import commands
from services.anatomy.service.model_io import load_model, save_model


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
