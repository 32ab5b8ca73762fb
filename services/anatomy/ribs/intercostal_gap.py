"""Free gap between neighbouring rib tubes at an exam point: room left for the probe.

The design requires gap ≥ 2 × tool radius + 5 mm. The gap is the smallest distance between the
surfaces of the two tubes that bound the exam point's intercostal space, near the point.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d

TOOL_RADIUS_M = 0.002
GAP_MARGIN_M = 0.005
REQUIRED_GAP_M = 2 * TOOL_RADIUS_M + GAP_MARGIN_M
NEAR_RADIUS_M = 0.04


def surface_distance(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    scene = o3d.t.geometry.RaycastingScene()
    mesh = o3d.t.geometry.TriangleMesh()
    mesh.vertex.positions = o3d.core.Tensor(np.asarray(vertices, np.float32))
    mesh.triangle.indices = o3d.core.Tensor(np.asarray(faces, np.int32))
    scene.add_triangles(mesh)
    return scene.compute_distance(o3d.core.Tensor(np.asarray(points, np.float32))).numpy()


def free_gap_at(
    point: np.ndarray,
    upper: tuple[np.ndarray, np.ndarray],
    lower: tuple[np.ndarray, np.ndarray],
    near_radius_m: float = NEAR_RADIUS_M,
) -> float:
    """Smallest upper-to-lower tube surface distance among upper vertices near `point`."""
    vertices, _ = upper
    near = np.linalg.norm(vertices - point, axis=1) < near_radius_m
    if not near.any():
        near = np.ones(len(vertices), bool)
    return float(surface_distance(vertices[near], *lower).min())
