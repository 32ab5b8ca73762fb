"""The whole fit, request to model: captures → scan → body fit → ribs and fixtures → model.

This is what the anatomy service and `pleura anatomy fit` call. It holds no transport: pass a
progress callback to publish progress.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from schemas.anatomy_model import AnatomyModel
from schemas.fit_request import Capture
from services.anatomy.capture.scan_preparation import Scan, prepare_scan
from services.anatomy.capture.segmentation import PersonSegmenter
from services.anatomy.fit.anny_body_model import load_anny_body_model
from services.anatomy.fit.body_fit import BodyFitResult, FitConfig, fit_body
from services.anatomy.fit.body_model import BodyModel
from services.anatomy.ribs.anatomy_geometry import AnatomyGeometry, build_anatomy_geometry
from services.anatomy.ribs.model_builder import build_anatomy_model

ProgressCallback = Callable[[str, float, str], None]
"""(stage, fraction done, message)."""


@dataclass
class FitOutcome:
    model: AnatomyModel
    geometry: AnatomyGeometry
    body_fit: BodyFitResult
    scan: Scan


def configure_torch_threads() -> None:
    """Use the cores we have, no more: oversubscription slows a 2-core machine down."""
    wanted = int(os.environ.get("PLEURA_TORCH_THREADS", min(4, os.cpu_count() or 1)))
    if torch.get_num_threads() != wanted:
        torch.set_num_threads(wanted)


def fit_anatomy(
    captures: list[Capture],
    subject_id: str,
    body_model: BodyModel | None = None,
    config: FitConfig | None = None,
    segmenter: PersonSegmenter | None = None,
    progress: ProgressCallback | None = None,
) -> FitOutcome:
    configure_torch_threads()
    started = time.perf_counter()
    notify = progress or (lambda stage, fraction, message: None)
    notify("scan", 0.0, "segmenting and merging the captures")
    scan = prepare_scan(captures, segmenter)
    t_scan = time.perf_counter()
    model = body_model or load_anny_body_model()
    notify("body_fit", 0.1, f"fitting {model.name} to {len(scan.points)} scan points")
    result = fit_body(model, scan.points, scan.camera_centres, config)
    t_fit = time.perf_counter()
    notify("ribs", 0.9, "rib cage, projection, tubes, exam points")
    geometry = build_anatomy_geometry(
        result.vertices,
        model.faces,
        result.joints,
        model.landmark_vertex_ids,
        torso_face_mask=model.torso_face_mask,
    )
    t_geometry = time.perf_counter()
    metrics: dict[str, float] = {
        "scan_points": float(len(scan.points)),
        "icp_fitness": float(np.mean(scan.merge.fitness[1:]))
        if len(scan.merge.fitness) > 1
        else 1.0,
        "icp_inlier_rmse_m": float(np.mean(scan.merge.inlier_rmse_m[1:]))
        if len(scan.merge.inlier_rmse_m) > 1
        else 0.0,
        "chamfer_mm": result.stages[-1].chamfer_end_mm if result.stages else float("nan"),
    }
    for stage in result.stages:
        metrics[f"chamfer_mm_after_{stage.name}"] = stage.chamfer_end_mm
    timings = {
        "scan_s": t_scan - started,
        "body_fit_s": t_fit - t_scan,
        "anatomy_s": t_geometry - t_fit,
    }
    for stage in result.stages:
        timings[f"stage_{stage.name}_s"] = stage.seconds
    parameters = {
        "body": result.parameters.as_dict(),
        "shape_labels": list(model.shape_labels),
        "pose_bones": list(model.pose_bone_labels),
        "icp_corrections": [c.tolist() for c in scan.merge.corrections],
        "fit_mode": (config or FitConfig()).mode,
        "fit_report": result.report_lines(),
    }
    timings["total_s"] = time.perf_counter() - started
    anatomy = build_anatomy_model(geometry, subject_id, model.name, parameters, metrics, timings)
    anatomy.timings_s["total_s"] = time.perf_counter() - started
    notify("done", 1.0, f"model {anatomy.model_id}")
    return FitOutcome(anatomy, geometry, result, scan)
