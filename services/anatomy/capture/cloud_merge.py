"""Merge the cameras' patient clouds with open3d's robust ICP (paper: compensates the cameras'
calibration inaccuracies).

Every further camera is registered onto the first one by point-to-plane ICP with a Tukey
robust kernel, coarse to fine. The first camera's own error to the robot stays: the model
carries it, as in the clinic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from services.anatomy.capture.segmentation import voxel_downsample

ICP_SCHEDULE: tuple[tuple[float, float, int], ...] = ((0.05, 0.03, 30), (0.025, 0.01, 30))
"""(max correspondence distance m, Tukey k m, iterations) per level."""
NORMAL_RADIUS_M = 0.05
ICP_VOXEL_M = 0.015
CORE_RADIUS_M = 0.3
"""ICP uses the trunk, head and legs (within this horizontal radius of the cloud's median):
the outstretched arms overlap little between the two views and let the solution slide."""


@dataclass
class MergeResult:
    points: np.ndarray
    """Merged cloud, robot base frame, voxel-downsampled."""
    corrections: list[np.ndarray]
    """Per camera, the 4×4 correction applied in the base frame (identity for the first)."""
    fitness: list[float]
    inlier_rmse_m: list[float]


def _cloud(points: np.ndarray) -> o3d.geometry.PointCloud:
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, float)))
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=NORMAL_RADIUS_M, max_nn=40))
    return cloud


def register_robust_icp(
    source: np.ndarray, target: np.ndarray, schedule=ICP_SCHEDULE
) -> tuple[np.ndarray, float, float]:
    """4×4 transform taking `source` onto `target` (both in the base frame)."""
    reg = o3d.pipelines.registration
    src, dst = _cloud(source), _cloud(target)
    transform = np.eye(4)
    fitness = rmse = 0.0
    for max_distance, tukey_k, iterations in schedule:
        estimation = reg.TransformationEstimationPointToPlane(reg.TukeyLoss(k=tukey_k))
        result = reg.registration_icp(
            src,
            dst,
            max_distance,
            transform,
            estimation,
            reg.ICPConvergenceCriteria(max_iteration=iterations),
        )
        transform = np.asarray(result.transformation)
        fitness, rmse = float(result.fitness), float(result.inlier_rmse)
    return transform, fitness, rmse


def merge_clouds(clouds: list[np.ndarray], voxel_m: float = 0.01) -> MergeResult:
    if not clouds:
        raise ValueError("no clouds to merge")
    down = [voxel_downsample(np.asarray(c, float), voxel_m) for c in clouds]
    cores = [_core(voxel_downsample(np.asarray(c, float), ICP_VOXEL_M)) for c in clouds]
    merged = [down[0]]
    corrections = [np.eye(4)]
    fitness, rmse = [1.0], [0.0]
    for cloud, core in zip(down[1:], cores[1:], strict=True):
        transform, fit, err = register_robust_icp(core, cores[0])
        merged.append(cloud @ transform[:3, :3].T + transform[:3, 3])
        corrections.append(transform)
        fitness.append(fit)
        rmse.append(err)
    points = voxel_downsample(np.vstack(merged), voxel_m)
    return MergeResult(points, corrections, fitness, rmse)


def _core(points: np.ndarray) -> np.ndarray:
    centre = np.median(points, axis=0)
    return points[np.linalg.norm(points[:, :2] - centre[:2], axis=1) < CORE_RADIUS_M]
