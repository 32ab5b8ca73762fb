"""Checks of the meshes the virtual fixtures get, with trimesh (independent of the fixtures'
own topology code): closed, consistently wound, outward-facing tubes; consistently wound
skins whose stored normals are their winding's and point out of the body."""

from __future__ import annotations

import numpy as np
import trimesh


def as_trimesh(vertices: np.ndarray, faces: np.ndarray) -> trimesh.Trimesh:
    """The mesh exactly as given: no vertex merging, no reordering, no repair."""
    return trimesh.Trimesh(
        np.asarray(vertices, np.float64), np.asarray(faces, np.int64), process=False
    )


def same_way_edges(faces: np.ndarray) -> int:
    """Directed edges that more than one face runs in the same direction."""
    f = np.asarray(faces, np.int64)
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    _, counts = np.unique(directed, axis=0, return_counts=True)
    return int((counts > 1).sum())


def assert_closed_outward_tube(vertices: np.ndarray, faces: np.ndarray, name: str) -> None:
    """One closed body, every edge run once each way, normals out, positive volume."""
    mesh = as_trimesh(vertices, faces)
    assert same_way_edges(faces) == 0, f"{name}: faces wound against each other"
    assert mesh.is_winding_consistent, f"{name}: inconsistent winding"
    assert mesh.is_watertight, f"{name}: not watertight"
    assert mesh.body_count == 1, f"{name}: {mesh.body_count} bodies"
    assert mesh.euler_number == 2, f"{name}: not a sphere-like closed surface"
    # Closed and consistently wound, a positive volume means every normal points out.
    assert mesh.volume > 0.0, f"{name}: wound inward (volume {mesh.volume:.3g})"
    assert mesh.is_volume, f"{name}: not a valid volume"


def assert_oriented_skin(
    vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray, name: str
) -> trimesh.Trimesh:
    """Consistently wound, and the stored face normals are the winding's (unit)."""
    mesh = as_trimesh(vertices, faces)
    assert same_way_edges(faces) == 0, f"{name}: faces wound against each other"
    assert mesh.is_winding_consistent, f"{name}: inconsistent winding"
    normals = np.asarray(normals, np.float64)
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-4)
    agree = np.einsum("ij,ij->i", mesh.face_normals, normals)
    assert agree.min() > 0.999, f"{name}: stored normals disagree with the winding"
    return mesh
