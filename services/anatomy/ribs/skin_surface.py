"""Ray casting and closest-point queries on a skin mesh (open3d), with outward face normals."""

from __future__ import annotations

import numpy as np
import open3d as o3d


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit face normals by the right-hand rule of the face winding."""
    v = vertices[faces]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.maximum(length, 1e-15)


class SkinSurface:
    """The skin as a ray-casting scene, so ribs and landmarks can be put on it."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        self.vertices = np.asarray(vertices, dtype=np.float64)
        self.faces = np.asarray(faces, dtype=np.int32)
        self.face_normals = face_normals(self.vertices, self.faces)
        self._scene = o3d.t.geometry.RaycastingScene()
        mesh = o3d.t.geometry.TriangleMesh()
        mesh.vertex.positions = o3d.core.Tensor(self.vertices.astype(np.float32))
        mesh.triangle.indices = o3d.core.Tensor(self.faces)
        self._scene.add_triangles(mesh)

    def cast(self, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First hit distance along unit directions (inf when missed) and hit face id (-1)."""
        rays = np.concatenate([origins, directions], axis=1).astype(np.float32)
        answer = self._scene.cast_rays(o3d.core.Tensor(rays))
        distance = answer["t_hit"].numpy().astype(np.float64)
        face = answer["primitive_ids"].numpy().astype(np.int64)
        face[~np.isfinite(distance)] = -1
        return distance, face

    def closest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest skin points and their face ids."""
        answer = self._scene.compute_closest_points(
            o3d.core.Tensor(np.asarray(points, dtype=np.float32))
        )
        return (
            answer["points"].numpy().astype(np.float64),
            answer["primitive_ids"].numpy().astype(np.int64),
        )

    def distance(self, points: np.ndarray) -> np.ndarray:
        return (
            self._scene.compute_distance(o3d.core.Tensor(np.asarray(points, dtype=np.float32)))
            .numpy()
            .astype(np.float64)
        )
