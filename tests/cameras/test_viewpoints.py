"""The tripod views: on the robot's side of the patient, 1.5–2 m away, looking at the chest."""

from __future__ import annotations

import numpy as np

from schemas.jpeg import decode_image, encode_jpeg
from services.cameras.viewpoints import intrinsics, tripod_views
from services.geometry import so3


def test_two_views_from_the_robot_side_looking_at_the_chest() -> None:
    chest = np.array([1.2, 0.0, 0.45])
    views = tripod_views(chest, np.array([-1.0, 0.0, 0.0]))
    assert [v.name for v in views] == ["tripod0", "tripod1"]
    ys = []
    for view in views:
        p = view.position()
        assert 1.5 <= np.linalg.norm(p - chest) <= 2.0
        assert p[0] < chest[0] - 1.0  # in front of the patient, where the robot is
        r = view.rotation()
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
        to_chest = (chest - p) / np.linalg.norm(chest - p)
        assert r[:, 2] @ to_chest > 0.99  # optical axis at the chest
        assert r[:, 1][2] < 0  # image y points down
        np.testing.assert_allclose(so3.to_matrix_array(so3.from_matrix_array(r)), r, atol=1e-9)
        ys.append(p[1])
    assert ys[0] * ys[1] < 0  # one on each side of the robot


def test_intrinsics_of_the_renderer() -> None:
    k = np.array(intrinsics(320, 240, 45.0)).reshape(3, 3)
    assert k[0, 2] == 160 and k[1, 2] == 120
    assert np.isclose(120 / k[1, 1], np.tan(np.radians(22.5)))


def test_jpeg_round_trip() -> None:
    image = np.zeros((24, 32, 3), np.uint8)
    image[:, 16:] = (200, 120, 40)
    back = decode_image(encode_jpeg(image))
    assert back.shape == image.shape
    assert np.abs(back.astype(int) - image).mean() < 6
