"""The parametric rib cage, its projection on the skin and the tubes."""

from __future__ import annotations

import numpy as np
import open3d as o3d

from services.anatomy.ribs.exam_points import mid_clavicular_cut
from services.anatomy.ribs.rib_cage import SIDES
from services.anatomy.ribs.rib_tubes import MAX_CHORD_ERROR_M, TUBE_LAMBDA


def test_rib_cage_has_12_ribs_inside_the_skin(subject):
    cage = subject.geometry.rib_cage
    skin = subject.geometry.skin
    frame = cage.frame
    assert len(cage.ribs) == 24
    for rib in cage.ribs.values():
        anterior = rib.azimuth_deg < 120
        centre = rib.centre[anterior]
        radius = np.linalg.norm(centre - frame.closest_axis_point(centre), axis=1)
        directions = (centre - frame.closest_axis_point(centre)) / radius[:, None]
        hit, _ = skin.cast(frame.closest_axis_point(centre), directions)
        assert np.all(radius < hit), f"rib {rib.index} {rib.side} pokes out of the skin"
        assert 0.008 <= rib.height_m / frame.scale <= 0.015
    for index in range(1, 8):
        assert cage.rib(index, "left").cartilage.any()  # true ribs reach the sternum
    sternum_length = np.linalg.norm(np.diff(cage.sternum, axis=0), axis=1).sum()
    assert 0.17 * frame.scale <= sternum_length <= 0.24 * frame.scale


def test_anterior_intercostal_spaces_in_anatomical_range(body_model):
    import torch

    from services.anatomy.ribs.anatomy_geometry import build_anatomy_geometry

    with torch.no_grad():
        out = body_model.forward(body_model.default_parameters())
    geometry = build_anatomy_geometry(
        out.vertices.double().numpy(),
        body_model.faces,
        {k: v.double().numpy() for k, v in out.joints.items()},
        body_model.landmark_vertex_ids,
        torso_face_mask=body_model.torso_face_mask,
    )
    frame = geometry.frame
    for side in SIDES:
        for index in (2, 3, 4):
            upper = geometry.rib_cage.rib(index, side)
            lower = geometry.rib_cage.rib(index + 1, side)
            # on the mid-clavicular line, border to border
            cut_u = mid_clavicular_cut(geometry.projected[(index, side)], frame)
            cut_l = mid_clavicular_cut(geometry.projected[(index + 1, side)], frame)
            spacing = float(frame.height_of(cut_u[None])[0] - frame.height_of(cut_l[None])[0])
            space = spacing - 0.5 * (upper.height_m + lower.height_m)
            assert 0.013 <= space <= 0.027, (side, index, space)


def test_projected_ribs_lie_on_the_skin(fitted):
    geometry = fitted.geometry
    for (index, side), projected in geometry.projected.items():
        for curve in (projected.superior_skin, projected.inferior_skin, projected.centre_line):
            assert geometry.skin.distance(curve).max() < 5e-4, (index, side)
        # the centre line lies between its borders: d̄ is about half a rib height
        assert 0.003 < projected.mean_border_distance_m < 0.015


def _o3d_mesh(vertices, faces):
    return o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(np.asarray(vertices, float)),
        o3d.utility.Vector3iVector(np.asarray(faces, np.int32)),
    )


def test_tubes_are_watertight_and_contain_their_centre_lines(fitted):
    for tube in fitted.model.tubes:
        mesh = _o3d_mesh(tube.vertices, tube.faces)
        assert mesh.is_watertight() and mesh.is_orientable()
        assert not mesh.is_self_intersecting()
        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
        inner = np.asarray(tube.centre_line, np.float32)[1:-1]
        occupancy = scene.compute_occupancy(o3d.core.Tensor(inner)).numpy()
        assert occupancy.all(), f"tube {tube.rib_id} misses part of its centre line"
        assert np.isclose(tube.major_axis_m, TUBE_LAMBDA * tube.mean_border_distance_m)
        assert np.isclose(tube.minor_axis_m, 2.0 / 3.0 * tube.major_axis_m)


def test_tube_chord_error_within_half_a_millimetre(fitted):
    for tube in fitted.geometry.tubes.values():
        assert tube.chord_error_m <= MAX_CHORD_ERROR_M
        spacing = np.linalg.norm(np.diff(tube.centre_line, axis=0), axis=1).max()
        # sagitta along the sweep, with a generous 3 cm radius of curvature
        assert spacing**2 / (8 * 0.03) <= MAX_CHORD_ERROR_M
