"""The rib-direction field: unit, tangent to the skin, no sign flips between neighbours."""

from __future__ import annotations

import numpy as np


def _neighbour_pairs(faces: np.ndarray) -> np.ndarray:
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    owner = np.tile(np.arange(len(faces)), 3)
    key = np.sort(edges, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, owner = key[order], owner[order]
    same = (key[1:] == key[:-1]).all(axis=1)
    return np.stack([owner[:-1][same], owner[1:][same]], axis=1)


def test_rib_direction_field_has_one_consistent_sign(fitted):
    model = fitted.model
    field = np.asarray(model.rib_direction, float)
    normals = np.asarray(model.skin_face_normals, float)
    assert np.allclose(np.linalg.norm(field, axis=1), 1.0, atol=1e-4)
    assert np.abs((field * normals).sum(1)).max() < 1e-3
    faces = np.asarray(model.skin_faces)
    vertices = np.asarray(model.skin_vertices, float)
    frame = fitted.geometry.frame
    centroids = vertices[faces].mean(1)
    height = frame.height_of(centroids)
    radial = np.linalg.norm(centroids - frame.closest_axis_point(centroids), axis=1)
    chest = (
        (fitted.geometry.skin.faces.shape[0] == len(faces))
        & (height > frame.jugular_height_m - 0.30)
        & (height < frame.jugular_height_m)
        & (radial < 0.2)
    )
    pairs = _neighbour_pairs(faces)
    pairs = pairs[chest[pairs[:, 0]] & chest[pairs[:, 1]]]
    assert len(pairs) > 1000
    dots = (field[pairs[:, 0]] * field[pairs[:, 1]]).sum(1)
    assert dots.min() > 0.0, f"{(dots <= 0).sum()} sign flips"


def test_exam_point_rib_direction_runs_along_the_ribs(fitted):
    frame = fitted.geometry.frame
    for point in fitted.model.exam_points:
        direction = np.asarray(point.rib_direction)
        assert abs(direction @ frame.up) < 0.5  # ribs run roughly across the body
        assert abs(direction @ np.asarray(point.normal)) < 1e-3
