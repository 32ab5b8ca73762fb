"""The ground-truth subject as ray-casting structures: skin, rib solids and pleura.

The ultrasound image and the acquisition validity come from the ground truth only (never from
the fitted model). Each of the three surfaces gets its own open3d `RaycastingScene`, so one
cast per surface gives the first hit on each (the skin entry, the first bone, the pleura) for
all scan lines at once, in tens of microseconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from services.ultrasound.pleura_surface import PLEURA_BELOW_RIB_M, pleura_mesh


def _scene(vertices: np.ndarray, faces: np.ndarray) -> o3d.t.geometry.RaycastingScene:
    scene = o3d.t.geometry.RaycastingScene()
    mesh = o3d.t.geometry.TriangleMesh()
    mesh.vertex.positions = o3d.core.Tensor(np.ascontiguousarray(vertices, np.float32))
    mesh.triangle.indices = o3d.core.Tensor(np.ascontiguousarray(faces, np.int32))
    scene.add_triangles(mesh)
    return scene


@dataclass(frozen=True)
class SurfaceHits:
    """First hit of each ray on one surface: distance along the ray (inf: none) and the
    unit normal of the triangle hit (zeros where none)."""

    t: np.ndarray
    normal: np.ndarray


class GroundTruthScene:
    """Skin, ribs (bone and cartilage as closed solids, sternum included) and pleura, all in
    the robot base frame."""

    def __init__(
        self,
        skin: tuple[np.ndarray, np.ndarray],
        ribs: tuple[np.ndarray, np.ndarray],
        pleura: tuple[np.ndarray, np.ndarray],
        *,
        name: str = "",
    ) -> None:
        self.name = name
        self.triangles = {"skin": len(skin[1]), "ribs": len(ribs[1]), "pleura": len(pleura[1])}
        self._skin = _scene(*skin)
        self._ribs = _scene(*ribs)
        self._pleura = _scene(*pleura)

    @staticmethod
    def _cast(scene, rays: o3d.core.Tensor) -> SurfaceHits:
        # One thread: the follower's 1 kHz loop shares the machine.
        out = scene.cast_rays(rays, nthreads=1)
        return SurfaceHits(out["t_hit"].numpy().astype(float), out["primitive_normals"].numpy())

    def cast(
        self, origins: np.ndarray, direction: np.ndarray
    ) -> tuple[SurfaceHits, SurfaceHits, SurfaceHits]:
        """First hits of parallel rays on (skin, ribs, pleura)."""
        origins = np.asarray(origins, np.float32)
        rays = np.empty((len(origins), 6), np.float32)
        rays[:, :3] = origins
        rays[:, 3:] = np.asarray(direction, np.float32)
        tensor = o3d.core.Tensor(rays)
        return (
            self._cast(self._skin, tensor),
            self._cast(self._ribs, tensor),
            self._cast(self._pleura, tensor),
        )


def distance_to_wall(
    solid: tuple[np.ndarray, np.ndarray], points: np.ndarray, directions: np.ndarray
) -> np.ndarray:
    """Distance from points inside a closed mesh to its wall along `directions` (inf: no hit),
    e.g. from rib centre points toward the spine: where the rib's deep face is."""
    rays = np.empty((len(points), 6), np.float32)
    rays[:, :3] = np.asarray(points, np.float32)
    rays[:, 3:] = np.asarray(directions, np.float32)
    out = _scene(*solid).cast_rays(o3d.core.Tensor(rays), nthreads=1)
    return out["t_hit"].numpy().astype(float)


def scene_from_ribs(
    skin: tuple[np.ndarray, np.ndarray],
    ribs: tuple[np.ndarray, np.ndarray],
    curves: dict[tuple[str, int], tuple[np.ndarray, np.ndarray]],
    name: str = "",
) -> GroundTruthScene:
    """The scene from meshes and rib curves: the pleura runs `PLEURA_BELOW_RIB_M` below each
    rib's deep face, measured on the rib solids from the centre line toward the spine."""
    depth = {}
    for key, (centre, outward) in curves.items():
        wall = distance_to_wall(ribs, centre, -outward)
        wall = wall[np.isfinite(wall) & (wall < 0.05)]
        if len(wall) == 0:
            raise ValueError(f"rib {key}: its centre line is not inside the rib solids")
        depth[key] = float(np.median(wall)) + PLEURA_BELOW_RIB_M
    return GroundTruthScene(skin, ribs, pleura_mesh(curves, depth), name=name)
