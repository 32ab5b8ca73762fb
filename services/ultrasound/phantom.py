"""Ribbed chest phantoms: skin, rib solids and rib curves without an Anny subject.

For tests and benchmarks on a clean checkout (a synthesised subject takes minutes to build):
a skin surface given as a function of two patch coordinates, u along the ribs and v across
them (upward), and ribs as elliptic tubes along u at given v, a soft-tissue depth under the
skin. `flat_phantom` is a plane facing the robot where the patient stands.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

RIB_THICKNESS_M = 0.007
"""Full axis of a rib's cross-section along the skin normal (as the synthetic subjects)."""
RIB_HEIGHT_M = 0.012

Surface = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
"""(u, v) arrays → (skin points (..., 3), unit inward normals (..., 3)), base frame."""


@dataclass
class Phantom:
    skin: tuple[np.ndarray, np.ndarray]
    ribs: tuple[np.ndarray, np.ndarray]
    curves: dict[tuple[str, int], tuple[np.ndarray, np.ndarray]]
    """(side, index) → (centre, outward) of each rib, as a ground truth's anatomy.npz."""
    rib_v: tuple[float, ...]
    tissue_m: float
    surface: Surface


def grid_mesh(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Triangles of a (rows, cols, 3) grid of points."""
    rows, cols = points.shape[:2]
    idx = np.arange(rows * cols).reshape(rows, cols)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    return points.reshape(-1, 3), faces.astype(np.int32)


def tube_mesh(
    centre: np.ndarray, outward: np.ndarray, thickness: float, height: float, around: int = 24
) -> tuple[np.ndarray, np.ndarray]:
    """A closed elliptic tube along `centre`: full axis `thickness` along `outward`, `height`
    across; both ends capped."""
    tangent = np.gradient(centre, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    across = np.cross(tangent, outward)
    theta = np.linspace(0.0, 2 * np.pi, around, endpoint=False)
    rings = (
        centre[:, None, :]
        + 0.5 * thickness * np.cos(theta)[None, :, None] * outward[:, None, :]
        + 0.5 * height * np.sin(theta)[None, :, None] * across[:, None, :]
    )
    n = len(centre)
    vertices = np.vstack([rings.reshape(-1, 3), centre[0], centre[-1]])
    ring = np.arange(n * around).reshape(n, around)
    nxt = np.roll(ring, -1, axis=1)
    a, b, c, d = ring[:-1], nxt[:-1], ring[1:], nxt[1:]
    side = np.concatenate([np.stack([a, b, d], -1), np.stack([a, d, c], -1)]).reshape(-1, 3)
    first, last = n * around, n * around + 1
    cap0 = np.stack([np.full(around, first), nxt[0], ring[0]], 1)
    cap1 = np.stack([np.full(around, last), ring[-1], nxt[-1]], 1)
    return vertices, np.vstack([side, cap0, cap1]).astype(np.int32)


def ribbed_phantom(
    surface: Surface,
    u_range: tuple[float, float],
    v_range: tuple[float, float],
    rib_v: Sequence[float],
    tissue_m: float = 0.015,
    rib_thickness_m: float = RIB_THICKNESS_M,
    rib_height_m: float = RIB_HEIGHT_M,
    step_m: float = 0.004,
    side: str = "left",
) -> Phantom:
    """Skin over the patch and one rib per `rib_v` (indexed 1, 2, ... from the top), whose
    superficial face lies `tissue_m` under the skin."""
    u = np.arange(u_range[0], u_range[1] + 1e-9, step_m)
    v = np.arange(v_range[0], v_range[1] + 1e-9, step_m)
    gu, gv = np.meshgrid(u, v)
    skin_points, _ = surface(gu, gv)
    skin = grid_mesh(skin_points)
    rib_u = np.arange(u_range[0] + 0.01, u_range[1] - 0.01 + 1e-9, 0.002)
    curves, parts = {}, []
    for k, vk in enumerate(sorted(rib_v, reverse=True), start=1):
        points, inward = surface(rib_u, np.full_like(rib_u, vk))
        centre = points + (tissue_m + 0.5 * rib_thickness_m) * inward
        curves[(side, k)] = (centre, -inward)
        parts.append(tube_mesh(centre, -inward, rib_thickness_m, rib_height_m))
    vertices, faces, offset = [], [], 0
    for pv, pf in parts:
        vertices.append(pv)
        faces.append(pf + offset)
        offset += len(pv)
    ribs = (np.vstack(vertices), np.vstack(faces))
    return Phantom(skin, ribs, curves, tuple(sorted(rib_v, reverse=True)), tissue_m, surface)


def plane_surface(origin: np.ndarray, along: np.ndarray, up: np.ndarray) -> Surface:
    """A plane through `origin`: u along `along`, v along `up`, inward = along × up."""
    origin, along, up = (np.asarray(a, float) for a in (origin, along, up))
    inward = np.cross(along, up)

    def surface(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u, v = np.asarray(u, float), np.asarray(v, float)
        points = origin + u[..., None] * along + v[..., None] * up
        return points, np.broadcast_to(inward, points.shape).copy()

    return surface


FACING_ROBOT_ORIGIN = np.array([0.95, 0.0, 0.40])
"""Where the patient's chest is in the robot base frame: skin facing the robot (−x)."""


def flat_phantom(
    rib_spacing_m: float = 0.030,
    ribs: int = 4,
    tissue_m: float = 0.015,
    origin: np.ndarray = FACING_ROBOT_ORIGIN,
) -> Phantom:
    """A flat chest facing the robot: skin plane x = origin x, ribs horizontal (along base y),
    `rib_spacing_m` apart centred on the origin height, so an intercostal space lies at v = 0
    when `ribs` is even. Inward = +x (the TCP z of a probe normal to the skin)."""
    surface = plane_surface(origin, along=(0.0, 1.0, 0.0), up=(0.0, 0.0, 1.0))
    rib_v = [(k - 0.5 * (ribs - 1)) * rib_spacing_m for k in range(ribs)]
    half = 0.5 * ribs * rib_spacing_m + 0.03
    return ribbed_phantom(surface, (-0.08, 0.08), (-half, half), rib_v, tissue_m)
