"""How far a fitted model is from its ground-truth subject (benchmark and tests only).

- skin error: two-sided distance between the fitted skin and the ground-truth torso surface
  (torso = trunk vertices, not the arms', between 10 cm below the navel and the jugular notch,
  within 25 cm of the spine axis), mean and 95th percentile;
- rib error: centre lines of ribs 1–5 on both sides, fitted against ground truth, symmetric
  mean point-to-polyline distance, in the robot base frame (calibration error counts);
- anthropometric errors: |ND|, |NRBB|, |NLBB| differences.
"""

from __future__ import annotations

import numpy as np

from services.anatomy.ribs.anatomy_geometry import TUBE_RIBS, AnatomyGeometry
from services.anatomy.ribs.anthropometry import anthropometric_measurements
from services.anatomy.ribs.rib_cage import SIDES
from services.anatomy.ribs.rib_projection import distance_to_polyline
from services.anatomy.ribs.skin_surface import SkinSurface
from services.anatomy.ribs.thorax_frame import ThoraxFrame

TORSO_RADIUS_M = 0.25
TORSO_BELOW_NAVEL_M = 0.10


def torso_vertex_mask(vertices: np.ndarray, frame: ThoraxFrame, navel: np.ndarray) -> np.ndarray:
    height = frame.height_of(vertices)
    radial = np.linalg.norm(vertices - frame.axis_point(height), axis=1)
    low = float(frame.height_of(navel[None])[0]) - TORSO_BELOW_NAVEL_M
    return (height > low) & (height < frame.jugular_height_m) & (radial < TORSO_RADIUS_M)


def anterior_skin_error_mm(truth: AnatomyGeometry, fitted: AnatomyGeometry) -> float:
    """Mean distance of the ground-truth anterior torso (the half the cameras see and the
    exam uses) to the fitted skin."""
    ids = truth.landmark_vertex_ids
    vertices = truth.skin.vertices
    mask = torso_vertex_mask(vertices, truth.frame, vertices[ids["navel"]])
    mask &= truth.trunk_vertex_mask
    mask &= (vertices - truth.frame.closest_axis_point(vertices)) @ truth.frame.anterior > 0
    return float(1000.0 * fitted.skin.distance(vertices[mask]).mean())


def skin_error_mm(truth: AnatomyGeometry, fitted: AnatomyGeometry) -> tuple[float, float]:
    ids = truth.landmark_vertex_ids
    mask = torso_vertex_mask(truth.skin.vertices, truth.frame, truth.skin.vertices[ids["navel"]])
    mask &= truth.trunk_vertex_mask
    to_fit = fitted.skin.distance(truth.skin.vertices[mask])
    fitted_mask = torso_vertex_mask(
        fitted.skin.vertices,
        fitted.frame,
        fitted.skin.vertices[fitted.landmark_vertex_ids["navel"]],
    )
    fitted_mask &= fitted.trunk_vertex_mask
    to_truth = truth.skin.distance(fitted.skin.vertices[fitted_mask])
    both = np.concatenate([to_fit, to_truth]) * 1000.0
    return float(both.mean()), float(np.percentile(both, 95))


def rib_error_mm(truth: AnatomyGeometry, fitted: AnatomyGeometry) -> float:
    errors = []
    for side in SIDES:
        for index in TUBE_RIBS:
            a = fitted.projected[(index, side)].centre_line
            b = truth.projected[(index, side)].centre_line
            errors.append(
                0.5 * (distance_to_polyline(a, b).mean() + distance_to_polyline(b, a).mean())
            )
    return float(1000.0 * np.mean(errors))


def anthropometric_errors_cm(truth: AnatomyGeometry, fitted: AnatomyGeometry) -> dict[str, float]:
    t = anthropometric_measurements(truth.skin.vertices, truth.landmark_vertex_ids)
    f = anthropometric_measurements(fitted.skin.vertices, fitted.landmark_vertex_ids)
    return {
        key.replace("_m", "_err_cm"): 100.0 * abs(f[key] - t[key])
        for key in ("nd_m", "nrbb_m", "nlbb_m")
    }


def evaluate_fit(truth: AnatomyGeometry, fitted: AnatomyGeometry) -> dict[str, float]:
    mean, p95 = skin_error_mm(truth, fitted)
    return {
        "skin_err_mm_mean": mean,
        "skin_err_mm_p95": p95,
        "skin_err_anterior_mm_mean": anterior_skin_error_mm(truth, fitted),
        "rib_err_mm": rib_error_mm(truth, fitted),
        **anthropometric_errors_cm(truth, fitted),
    }


def skin_surface_of(geometry: AnatomyGeometry) -> SkinSurface:
    return geometry.skin
