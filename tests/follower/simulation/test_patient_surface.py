"""The skin height field: analytic default, built from a mesh, and as MuJoCo collides it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from services.follower.simulation.mujoco_scene import build_scene
from services.follower.simulation.patient_surface import (
    FACING_ROBOT_ROTATION,
    ChestShape,
    chest_mesh,
    default_chest_surface,
    heightfield_from_mesh,
)

COLLISION_GROUP = np.array([1, 0, 0, 0, 0, 0], np.uint8)
"""Ray casts see geom group 0 only (the patient silhouette is visual group 1)."""


def test_default_chest_is_adult_sized_and_faces_the_robot():
    skin = default_chest_surface()
    shape = ChestShape()
    np.testing.assert_allclose(skin.outward_normal, [-1.0, 0.0, 0.0])
    sternum = skin.surface_point(0.0, 0.0)
    assert sternum[0] == pytest.approx(shape.front_x + shape.groove_depth, abs=1e-4)
    # flanks fall away: 12 cm to the side the skin is several cm further from the robot
    assert skin.surface_point(0.12, 0.0)[0] - sternum[0] > 0.02
    assert skin.half_extent[0] * 2 >= 0.28 and skin.half_extent[1] * 2 >= 0.4


def test_default_chest_is_not_convex():
    """The sternal groove: the midline is lower than 2 cm to either side (a convex hull
    would bridge it)."""
    skin = default_chest_surface()
    mid = skin.elevation(0.0, 0.0)
    assert skin.elevation(0.02, 0.0) > mid + 5e-4
    assert skin.elevation(-0.02, 0.0) > mid + 5e-4


def test_heightfield_from_mesh_reproduces_the_analytic_chest():
    skin = default_chest_surface()
    vertices, faces = chest_mesh(lateral=90, vertical=120)
    from_mesh = heightfield_from_mesh(
        vertices, faces, center=skin.center, half_extent=skin.half_extent
    )
    assert from_mesh.heights.shape == skin.heights.shape
    np.testing.assert_allclose(from_mesh.heights, skin.heights, atol=1e-4)


def test_heightfield_from_mesh_keeps_the_outer_surface_and_fits_its_extent():
    """Two parallel sheets: the z-buffer keeps the one facing the robot."""
    grid = np.linspace(-0.1, 0.1, 11)
    gy, gz = np.meshgrid(grid, grid)
    front = np.stack([np.full(gy.size, 0.9), gy.ravel(), 0.4 + gz.ravel()], axis=1)
    back = front + np.array([0.05, 0.0, 0.0])
    idx = np.arange(121).reshape(11, 11)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), \
        idx[1:, 1:].ravel()
    quads = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    vertices = np.vstack([back, front])
    faces = np.vstack([quads, quads + 121])
    field = heightfield_from_mesh(vertices, faces, FACING_ROBOT_ROTATION, resolution=0.01)
    assert field.half_extent == pytest.approx((0.1, 0.1))
    np.testing.assert_allclose(field.surface_point(0.03, -0.02)[0], 0.9, atol=1e-9)
    assert field.distance(np.array([0.85, 0.0, 0.4])) == pytest.approx(0.05)


@pytest.mark.parametrize("source", ["default", "mesh"])
def test_mujoco_collides_the_skin_where_the_heightfield_says(source: str):
    """Ray casts at random points hit the MuJoCo hfield on the HeightField's surface: the
    row/column layout, the normalisation and the pose are right."""
    if source == "default":
        skin = default_chest_surface()
    else:  # a tilted, curved sheet given as a mesh, as the anatomy ground truth would be
        ys, zs = np.meshgrid(np.linspace(-0.15, 0.15, 40), np.linspace(-0.2, 0.2, 50))
        xs = 0.9 + 0.1 * zs + 2.0 * ys**2
        vertices = np.stack([xs, ys, 0.4 + zs], -1).reshape(-1, 3)
        idx = np.arange(2000).reshape(50, 40)
        a, b, c, d = (idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(),
                      idx[1:, 1:].ravel())
        faces = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
        skin = heightfield_from_mesh(vertices, faces)
    scene = build_scene(skin)
    data = mujoco.MjData(scene.model)
    mujoco.mj_forward(scene.model, data)
    rng = np.random.default_rng(1)
    geom = np.zeros(1, np.int32)
    skin_geom = scene.model.geom("skin").id
    for _ in range(25):
        x = rng.uniform(-0.8, 0.8) * skin.half_extent[0]
        y = rng.uniform(-0.8, 0.8) * skin.half_extent[1]
        start = skin.center + skin.rotation @ np.array([x, y, 0.3])
        direction = -skin.outward_normal
        dist = mujoco.mj_ray(scene.model, data, start, direction, COLLISION_GROUP, 1, -1, geom)
        assert geom[0] == skin_geom
        hit = start + dist * direction
        assert abs(skin.distance(hit)) < 2e-4


def test_normal_below_matches_the_surface_normal():
    skin = default_chest_surface()
    rng = np.random.default_rng(4)
    for _ in range(20):
        x, y = rng.uniform(-0.12, 0.12), rng.uniform(-0.18, 0.18)
        above = skin.surface_point(x, y) + 0.02 * skin.outward_normal
        fast, reference = skin.normal_below(above), skin.surface_normal(x, y)
        assert np.linalg.norm(fast) == pytest.approx(1.0)
        assert np.degrees(np.arccos(min(1.0, fast @ reference))) < 2.0
