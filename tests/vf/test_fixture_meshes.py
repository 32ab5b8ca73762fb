"""The meshes the fixtures get: every tube closed, consistently wound and facing out, every
skin consistently wound with its winding's normals out of the body (checked with trimesh,
tests/mesh_checks.py); the fixtures refuse a tube that is not closed and consistent; and the
probe sphere cannot enter a tube through an end cap.

The fitted default patient's whole model (its ten tubes and its skin) is checked in
tests/anatomy/fit/test_model_meshes.py, on the anatomy tests' shared fit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
from mesh_checks import assert_closed_outward_tube, assert_oriented_skin, same_way_edges
from vf_tube_cases import random_tube

from services.anatomy.ribs.rib_tubes import sweep_elliptic_tube
from services.anatomy.synthetic.synthetic_anatomy import (
    chest_normal,
    rib_centre_line,
    synthetic_model,
    tube_mesh,
)
from services.vf.fixture_geometry import FixtureGeometry
from services.vf.params import VFParams
from services.vf.position_fixture import PositionFixture
from services.vf.qp_solver import make_solver
from services.vf.triangle_index import TriangleIndex
from services.vf.tube_interior import TubeInterior
from services.vf.tube_topology import V0, V1, TubeTopology

PARAMS = VFParams()
R = PARAMS.probe_radius_m
FITTED_RIB = Path(__file__).parent / "data" / "fitted_right_rib3.npz"
"""The right rib-3 tube of the fitted default patient (services.anatomy.ribs.rib_tubes)."""


@pytest.mark.parametrize(
    "kw", [{}, {"n_around": 16, "samples": 40}, {"n_around": 40, "samples": 200}]
)
def test_synthetic_tubes_are_closed_and_outward_and_the_skin_faces_out(kw):
    model = synthetic_model(**kw)
    assert len(model.tubes) == 10
    for tube in model.tubes:
        assert_closed_outward_tube(tube.vertices, tube.faces, f"synthetic {tube.rib_id}")
    assert_oriented_skin(model.skin_vertices, model.skin_faces, model.skin_face_normals, "skin")
    # Out of the body: the chest height field's analytic outward normal, face by face.
    centres = model.skin_vertices.astype(float)[model.skin_faces].mean(axis=1)
    out = chest_normal(centres[:, 0], centres[:, 1])
    assert np.einsum("ij,ij->i", out, model.skin_face_normals).min() > 0.99


def test_the_position_tests_random_tubes_are_closed_and_outward():
    rng = np.random.default_rng(7)
    for k in range(20):
        vertices, faces = random_tube(rng).mesh()
        assert_closed_outward_tube(vertices, faces, f"random tube {k}")


@pytest.mark.parametrize("twist", [0.0, 2.5])
@pytest.mark.parametrize("reverse", [False, True])
def test_swept_rib_tubes_are_closed_and_outward(twist, reverse):
    """The fitted model's sweep (services.anatomy.ribs.rib_tubes), on centre lines either
    way round and with a skin-normal hint that twists along the rib."""
    for side in ("right", "left"):
        for rib in range(1, 6):
            centre = rib_centre_line(side, rib, 80)
            centre = centre[::-1] if reverse else centre
            up = chest_normal(centre[:, 0], centre[:, 1])
            angle = np.linspace(0.0, twist, len(centre))[:, None]
            tangent = np.gradient(centre, axis=0)
            tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
            hint = up * np.cos(angle) + np.cross(tangent, up) * np.sin(angle)
            mesh = sweep_elliptic_tube(centre, hint, 0.018, 0.012)
            assert_closed_outward_tube(mesh.vertices, mesh.faces, f"swept {side} {rib}")


def test_the_fitted_rib_tube_is_closed_and_outward():
    data = np.load(FITTED_RIB)
    assert_closed_outward_tube(data["vertices"], data["faces"], "fitted right rib 3")


# -- the fixtures' own input check ---------------------------------------------------------
def _build(tubes):
    model = synthetic_model()
    return FixtureGeometry.build_from_arrays(
        tubes=tubes,
        rib_ids=[101 + k for k in range(len(tubes))],
        skin_vertices=model.skin_vertices,
        skin_faces=model.skin_faces,
        skin_normals=model.skin_face_normals,
        rib_direction=model.rib_direction,
        params=PARAMS,
    )


def _caps_wound_with_the_sides(n_around: int = 24):
    """A synthetic tube with the end caps the generator used to make: each cap fan runs its
    ring's edges the same way as the side does (24 directed edges twice per cap)."""
    centre = rib_centre_line("right", 3, 120)
    vertices, faces = tube_mesh(centre, chest_normal(centre[:, 0], centre[:, 1]), 0.009, 0.006,
                                n_around)  # fmt: skip
    bad = faces.copy()
    bad[-2 * n_around :] = bad[-2 * n_around :, ::-1]
    return vertices, bad


def test_the_old_cap_winding_had_48_same_way_edges_and_the_fixtures_refuse_it():
    vertices, bad = _caps_wound_with_the_sides()
    assert same_way_edges(bad) == 48
    good = synthetic_model().tubes[0]
    with pytest.raises(ValueError, match=r"rib id 102: 0 boundary edges, 48 edges run the same"):
        _build([(good.vertices, good.faces), (vertices, bad)])


def test_the_fixtures_refuse_an_open_tube():
    tube = synthetic_model().tubes[0]
    with pytest.raises(ValueError, match=r"rib id 101: 24 boundary edges"):
        _build([(tube.vertices, tube.faces[:-24])])  # the far cap left off


def test_a_consistently_wound_inward_tube_is_turned_outward_unchanged():
    tube = synthetic_model().tubes[0]
    outward = TubeTopology.build([(tube.vertices, tube.faces)], [tube.rib_id])
    inward = TubeTopology.build([(tube.vertices, tube.faces[:, ::-1])], [tube.rib_id])
    assert np.array_equal(outward.tri_data, inward.tri_data)
    assert np.array_equal(outward.feat_convex, inward.feat_convex)


# -- the caps hold the probe off ---------------------------------------------------------
def _fixture(vertices: np.ndarray, faces: np.ndarray) -> PositionFixture:
    topology = TubeTopology.build([(vertices, faces)], [103])
    corners = topology.tri_data[:, V0:V1].reshape(-1, 3, 3)
    index = TriangleIndex.build(corners, PARAMS.lookup_radius_m, PARAMS.index_cell_m)
    interior = TubeInterior.build(corners, PARAMS.interior_voxel_m)
    return PositionFixture(topology, index, interior, PARAMS, make_solver("daqp", PARAMS.max_rows))


def _cap(vertices: np.ndarray, faces: np.ndarray, centre: int):
    """Centre, outward unit normal and rim vertices of the cap fan around vertex `centre`
    (both generators put the two cap centres last). The fan is planar: its plane is fitted
    to the rim (float32 vertices tilt the small faces' own normals by ~1e-5)."""
    fan = faces[(faces == centre).any(axis=1)]
    a, b, c = (vertices[fan[:, k]] for k in range(3))
    face_normals = np.cross(b - a, c - a)
    face_normals /= np.linalg.norm(face_normals, axis=1, keepdims=True)
    rim = vertices[np.unique(fan[fan != centre])]
    normal = np.linalg.svd(rim - rim.mean(axis=0))[2][2]
    normal *= np.sign(normal @ face_normals.mean(axis=0))
    assert (face_normals @ normal).min() > 0.9999  # planar, one way
    assert abs((vertices[centre] - rim.mean(axis=0)) @ normal) < 1e-6
    return vertices[centre], normal, rim


def _tubes():
    synthetic = synthetic_model().tubes[2]
    data = np.load(FITTED_RIB)
    return {
        "synthetic": (synthetic.vertices.astype(float), synthetic.faces),
        "fitted": (data["vertices"].astype(float), data["faces"]),
    }


def _distance_to(triangles: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Exact distance from each point to the nearest of the triangles (trimesh)."""
    n, t = len(points), len(triangles)
    closest = trimesh.triangles.closest_point(
        np.tile(triangles, (n, 1, 1)), np.repeat(points, t, axis=0)
    )
    return np.linalg.norm(closest - np.repeat(points, t, axis=0), axis=1).reshape(n, t).min(1)


@pytest.mark.parametrize("which", ["synthetic", "fitted"])
def test_the_probe_sphere_does_not_enter_a_tube_through_a_cap(which):
    """Pushed into each cap, head on at points across it (centre to near the rim) and
    obliquely from outside the rim, the probe sphere's centre stays a probe radius from the
    mesh (exact point-triangle distance; a centre that got in would have crossed it). The
    generator's old caps, wound like their sides, let the sphere in by 0.08-0.1 mm."""
    vertices, faces = _tubes()[which]
    fx = _fixture(vertices, faces)
    triangles = vertices[faces]
    n_vertices = len(vertices)
    worst = -np.inf
    for centre_vertex in (n_vertices - 2, n_vertices - 1):
        centre, normal, rim = _cap(vertices, faces, centre_vertex)
        near = triangles[(np.linalg.norm(triangles - centre, axis=2) < 0.015).any(axis=1)]
        for j in range(0, len(rim), max(len(rim) // 6, 1)):
            radial = rim[j] - centre
            radial /= np.linalg.norm(radial)
            for k in (0.0, 0.5, 0.9):
                point = centre + k * (rim[j] - centre)
                for direction in (normal, (normal + radial) / np.sqrt(2.0)):
                    fx.reset(tuple(point + 0.01 * direction))
                    target = tuple(point - 0.01 * direction)
                    path, active = [], 0
                    for _ in range(400):
                        step = fx.step(target, PARAMS.nominal_dt_s, True)
                        active += step.active
                        path.append(step.position)
                    assert active > 0, "the cap never held the probe"
                    worst = max(worst, R - _distance_to(near, np.array(path)).min())
    assert worst < 2e-6, f"the probe sphere entered by {worst * 1e3:.4f} mm"
