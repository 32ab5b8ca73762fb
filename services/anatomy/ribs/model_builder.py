"""The wire model: a `schemas.AnatomyModel` from the fixtures' geometry, in the robot base frame."""

from __future__ import annotations

import hashlib
import time
from dataclasses import asdict
from typing import Any

import numpy as np

from schemas.anatomy_model import AnatomyModel, ExamPoint, RibTube
from services.anatomy.ribs.anatomy_geometry import AnatomyGeometry
from services.anatomy.ribs.anthropometry import anthropometric_measurements
from services.anatomy.ribs.intercostal_gap import REQUIRED_GAP_M, free_gap_at
from services.anatomy.ribs.rib_tubes import TUBE_LAMBDA

FRAME_ID = "robot_base"


def exam_point_gaps(geometry: AnatomyGeometry) -> dict[str, float]:
    """Free gap (m) between the two tubes bounding each exam point's intercostal space."""
    gaps = {}
    for site in geometry.exam_sites:
        upper = geometry.tubes[(site.intercostal_space, site.side)]
        lower = geometry.tubes[(site.intercostal_space + 1, site.side)]
        gaps[site.name] = free_gap_at(
            site.position, (upper.vertices, upper.faces), (lower.vertices, lower.faces)
        )
    return gaps


def _tangent(direction: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """`direction` projected on the plane normal to `normal`, unit (the ideal frame's x)."""
    along = direction - (direction @ normal) * normal
    return along / np.linalg.norm(along)


def build_anatomy_model(
    geometry: AnatomyGeometry,
    subject_id: str,
    body_model: str = "anny",
    parameters: dict[str, Any] | None = None,
    fit_metrics: dict[str, float] | None = None,
    timings_s: dict[str, float] | None = None,
    tube_lambda: float = TUBE_LAMBDA,
) -> AnatomyModel:
    skin = geometry.skin
    tubes = [
        RibTube(
            rib=index,
            side=side,
            vertices=tube.vertices.astype(np.float32),
            faces=tube.faces.astype(np.int32),
            centre_line=tube.centre_line.astype(np.float32),
            mean_border_distance_m=geometry.projected[(index, side)].mean_border_distance_m,
            major_axis_m=tube.major_axis_m,
            minor_axis_m=tube.minor_axis_m,
        )
        for (index, side), tube in sorted(
            geometry.tubes.items(), key=lambda kv: (kv[0][1], kv[0][0])
        )
    ]
    exam_points = [
        ExamPoint(
            name=site.name,
            side=site.side,
            intercostal_space=site.intercostal_space,
            position=tuple(float(x) for x in site.position),
            normal=tuple(float(x) for x in site.inward_normal),
            rib_direction=tuple(
                float(x) for x in _tangent(geometry.rib_direction[site.face], site.inward_normal)
            ),
        )
        for site in geometry.exam_sites
    ]
    gaps = exam_point_gaps(geometry)
    metrics = dict(fit_metrics or {})
    metrics.update({f"gap_{name}_m": gap for name, gap in gaps.items()})
    metrics["gap_min_m"] = min(gaps.values())
    metrics["gap_required_m"] = REQUIRED_GAP_M
    measurements = anthropometric_measurements(skin.vertices, geometry.landmark_vertex_ids)
    metrics.update(measurements)
    params = {
        "body_model": body_model,
        "tube_lambda": tube_lambda,
        "minor_over_major": 2.0 / 3.0,
        "thorax_frame": geometry.frame.as_dict(),
        "rib_cage": asdict(geometry.rib_cage.parameters),
        "landmark_vertex_ids": dict(geometry.landmark_vertex_ids),
        "exam_point_faces": {s.name: s.face for s in geometry.exam_sites},
        **(parameters or {}),
    }
    digest = hashlib.sha1(np.ascontiguousarray(skin.vertices.astype(np.float32)).tobytes())
    return AnatomyModel(
        epoch=0,
        seq=0,
        send_time_ns=time.monotonic_ns(),
        model_id=digest.hexdigest()[:16],
        subject_id=subject_id,
        frame_id=FRAME_ID,
        body_model=body_model,
        skin_vertices=skin.vertices.astype(np.float32),
        skin_faces=skin.faces.astype(np.int32),
        skin_face_normals=skin.face_normals.astype(np.float32),
        rib_direction=geometry.rib_direction.astype(np.float32),
        tubes=tubes,
        exam_points=exam_points,
        parameters=params,
        fit_metrics={k: float(v) for k, v in metrics.items()},
        timings_s=dict(timings_s or {}),
    )
