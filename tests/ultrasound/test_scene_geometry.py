"""The ground-truth scene: pleura loft, scan lines, and the synthesised default patient."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from services.geometry import so3
from services.ultrasound.pleura_surface import loft_between


def test_the_pleura_is_lofted_only_where_ribs_run_side_by_side() -> None:
    along = np.linspace(0.0, 0.10, 51)[:, None]
    upper = np.hstack([along, np.full_like(along, 0.03), np.zeros_like(along)])
    short = along[10:41]  # 0.02 .. 0.08
    lower = np.hstack([short, np.zeros_like(short), np.zeros_like(short)])[::-1]  # reversed
    vertices, faces = loft_between(upper, lower)
    assert len(faces) > 0
    x = vertices[:, 0]
    # Only over the overlap (a sample or so inside the shorter rib's ends), nowhere else.
    assert 0.02 <= x.min() <= 0.026 and 0.074 <= x.max() <= 0.08
    assert set(np.round(vertices[:, 1], 6)) == {0.0, 0.03}
    # Rungs straight across (the ribs are parallel): same x at both ends of each rung.
    half = len(vertices) // 2
    assert np.allclose(vertices[:half, 0], vertices[half:, 0], atol=1e-9)


def test_scan_lines_on_the_phantom(scene, poses) -> None:
    from services.ultrasound.linear_array import LinearArray
    from services.ultrasound.scan_geometry import cast_scan_lines

    array = LinearArray()
    position = np.array([poses.skin_x - 0.001, 0.0, poses.intercostal_z])  # 1 mm in front
    lines = cast_scan_lines(scene, array, position, poses.normal)
    assert np.allclose(lines.lateral_m[[0, -1]], [-0.02 + 0.02 / 128, 0.02 - 0.02 / 128])
    assert np.allclose(lines.gap_m, 0.001, atol=1e-6)
    assert np.allclose(lines.pleura_depth_m, poses.pleura_rest_depth, atol=1e-5)
    assert np.isinf(lines.rib_depth_m).all()
    assert np.allclose(lines.pleura_incidence_rad, 0.0, atol=1e-3)
    on_rib = cast_scan_lines(scene, array, position + np.array([0.0, 0.0, 0.015]), poses.normal)
    assert np.allclose(on_rib.rib_depth_m, poses.rib_top_rest_depth, atol=1e-4)


@pytest.mark.slow
def test_the_four_exam_points_of_the_default_patient_give_valid_frames(
    default_patient_root: Path,
) -> None:
    """At each exam point, probe normal to the skin with its lateral axis along the ribs, the
    ground truth's pleura shows through the intercostal space (the subject's own ribs, not
    the fitted model's). The patient is the session's, made as the demo makes it."""
    from services.ultrasound.ground_truth_io import load_ground_truth
    from services.ultrasound.simulator import UltrasoundSimulator

    subject = default_patient_root / "subjects" / "default"
    scene = load_ground_truth(subject)
    simulator = UltrasoundSimulator(scene)
    with np.load(subject / "ground_truth" / "anatomy.npz") as data:
        for side in ("right", "left"):
            for space in (2, 4):
                name = f"{side}_ics{space}_mcl"
                p, z = data[f"exam_{name}_position"], data[f"exam_{name}_inward_normal"]
                tangent = np.zeros(3)
                for rib in (space, space + 1):
                    c = data[f"skin_rib_{side}_{rib}_centre_line"]
                    j = int(np.clip(np.argmin(np.linalg.norm(c - p, axis=1)), 1, len(c) - 2))
                    t = c[j + 1] - c[j - 1]
                    tangent += t / np.linalg.norm(t)
                orientation = so3.frame(z, tangent)  # x along the ribs
                frame = simulator.frame(p + 0.002 * z, orientation, np.r_[-3 * z, 0, 0, 0])
                v = frame.validity
                assert v.valid, (name, v)
                assert abs(v.tilt_rad) < math.radians(10)
