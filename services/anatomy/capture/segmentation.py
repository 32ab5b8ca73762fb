"""Which points of a capture are the patient: an interface and a dependable geometric default.

The paper filters the clouds with YOLOv8-seg masks; a learned segmenter can be plugged in
behind `PersonSegmenter` (it receives the capture too, for its colour image). The default
works on geometry alone, in the robot base frame: drop large planes (floor, walls), crop to
the patient workspace, cluster (DBSCAN) and keep the cluster that stands like a person.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import open3d as o3d

from schemas.fit_request import Capture
from services.anatomy.capture.patient_placement import PATIENT_WORKSPACE


class NoPersonFound(ValueError):
    """Raised when a capture holds nothing that looks like a standing patient."""


class PersonSegmenter(Protocol):
    def segment(
        self, points: np.ndarray, capture: Capture | None = None, pixels: np.ndarray | None = None
    ) -> np.ndarray:
        """Boolean mask over `points` (robot base frame), True on the patient."""
        ...


def voxel_groups(points: np.ndarray, voxel_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Voxel centroids and, per point, the index of its voxel."""
    keys = np.floor(points / voxel_m).astype(np.int64)
    keys -= keys.min(axis=0)
    span = keys.max(axis=0) + 1
    linear = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
    _, inverse = np.unique(linear, return_inverse=True)
    inverse = inverse.ravel()
    counts = np.bincount(inverse)
    centroids = np.stack(
        [np.bincount(inverse, weights=points[:, i]) / counts for i in range(3)], axis=1
    )
    return centroids, inverse


def voxel_downsample(points: np.ndarray, voxel_m: float) -> np.ndarray:
    return voxel_groups(points, voxel_m)[0]


@dataclass
class GeometricPersonSegmenter:
    voxel_m: float = 0.02
    plane_threshold_m: float = 0.05
    min_plane_area_m2: float = 1.5
    """A plane covering more than this is floor or wall: a person in T-pose covers far less
    of any plane (arms and trunk are thin slabs)."""
    max_planes: int = 4
    ransac_sample: int = 12000
    min_plane_fraction: float = 0.1
    """A background plane holds at least this share of the cloud (a person holds far less)."""
    cluster_eps_m: float = 0.06
    min_person_height_m: float = 1.0
    workspace: dict[str, tuple[float, float]] = field(
        default_factory=lambda: dict(PATIENT_WORKSPACE)
    )
    seed: int = 0

    def segment(
        self, points: np.ndarray, capture: Capture | None = None, pixels: np.ndarray | None = None
    ) -> np.ndarray:
        points = np.asarray(points, dtype=np.float64)
        if len(points) == 0:
            raise NoPersonFound("empty cloud")
        planes = self._background_planes(points)
        in_box = self._crop(points)
        if in_box.sum() < 50:
            raise NoPersonFound("nothing inside the patient workspace")
        centroids, inverse = voxel_groups(points[in_box], self.voxel_m)
        keep = np.ones(len(centroids), bool)
        for plane in planes:
            keep &= np.abs(centroids @ plane[:3] + plane[3]) >= self.plane_threshold_m
        labels = np.full(len(centroids), -1)
        candidates = np.flatnonzero(keep)
        if len(candidates) < 50:
            raise NoPersonFound("nothing left after removing planes and cropping")
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(centroids[candidates]))
        labels[candidates] = np.asarray(
            cloud.cluster_dbscan(eps=self.cluster_eps_m, min_points=4, print_progress=False)
        )
        best, best_size = -1, 0
        for label in np.unique(labels[labels >= 0]):
            members = centroids[labels == label]
            height = members[:, 2].max() - members[:, 2].min()
            if height >= self.min_person_height_m and len(members) > best_size:
                best, best_size = int(label), len(members)
        if best < 0:
            raise NoPersonFound("no cluster stands like a person")
        mask = np.zeros(len(points), bool)
        mask[in_box] = (labels == best)[inverse]
        return mask

    def _crop(self, points: np.ndarray) -> np.ndarray:
        inside = np.ones(len(points), bool)
        for axis, name in enumerate("xyz"):
            lo, hi = self.workspace[name]
            inside &= (points[:, axis] >= lo) & (points[:, axis] <= hi)
        return inside

    def _background_planes(self, points: np.ndarray) -> list[np.ndarray]:
        """Large floor and wall planes, found by RANSAC on a subsample of the whole cloud."""
        rng = np.random.default_rng(self.seed)
        count = min(len(points), self.ransac_sample)
        sample = points[rng.choice(len(points), count, replace=False)]
        planes = []
        for _ in range(self.max_planes):
            if len(sample) < 100:
                break
            cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(sample))
            o3d.utility.random.seed(self.seed)
            plane, _ = cloud.segment_plane(self.plane_threshold_m, 3, 200)
            plane = np.asarray(plane) / np.linalg.norm(plane[:3])
            normal = plane[:3]
            inliers = np.abs(sample @ normal + plane[3]) < self.plane_threshold_m
            members = sample[inliers]
            if inliers.sum() < self.min_plane_fraction * len(sample):
                break
            horizontal, vertical = abs(normal[2]) > 0.9, abs(normal[2]) < 0.15
            is_background = (horizontal or vertical) and (
                _plane_area(members, normal) >= self.min_plane_area_m2
            )
            if not is_background:
                break
            planes.append(plane)
            sample = sample[~inliers]
        return planes


def _plane_area(points: np.ndarray, normal: np.ndarray, cell_m: float = 0.1) -> float:
    """Area covered by points on a plane, counted in occupied cells of the plane."""
    u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    cells = np.floor(np.stack([points @ u, points @ v], axis=1) / cell_m).astype(np.int64)
    return len(np.unique(cells, axis=0)) * cell_m * cell_m
