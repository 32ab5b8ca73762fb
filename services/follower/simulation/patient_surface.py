"""The patient's skin facing the robot, as a height field: what the probe can touch.

MuJoCo collides mesh geoms as their convex hulls, which would bridge the sternal groove and
the concave flanks of a real chest. A height field keeps the non-convex surface: each grid
cell is its own convex prism. The field lives in a patch frame whose z points out of the
chest toward the robot; elevation is measured along that z.

Two sources: `default_chest_surface()` (an analytic adult chest, until the anatomy ground
truth is available) and `heightfield_from_mesh()` (any skin triangle mesh in the robot base
frame, e.g. a synthetic subject's ground-truth skin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FACING_ROBOT_ROTATION = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
"""Patch axes (columns, in the base frame) for a patient standing at +x facing the robot:
x = −y_base (patient's left to right as the robot sees it), y = +z_base (up), z = −x_base."""


@dataclass(frozen=True)
class HeightField:
    """Elevations on a regular grid over [−rx, rx] × [−ry, ry] of the patch frame.

    `heights[i, j]` is the elevation at (x_j, y_i): rows run along patch y, columns along
    patch x (MuJoCo's hfield layout). `center` and `rotation` place the patch in the base
    frame; `base_thickness` is how far the solid extends below the lowest elevation.
    """

    center: np.ndarray
    rotation: np.ndarray
    half_extent: tuple[float, float]
    heights: np.ndarray
    base_thickness: float = 0.05

    def __post_init__(self) -> None:
        # float copies for the per-cycle queries (numpy scalar access costs ~0.5 µs each)
        object.__setattr__(self, "_c", tuple(np.asarray(self.center, float).tolist()))
        object.__setattr__(self, "_r", np.asarray(self.rotation, float).tolist())
        object.__setattr__(self, "_h", np.asarray(self.heights, float).tolist())

    @property
    def nrow(self) -> int:
        return self.heights.shape[0]

    @property
    def ncol(self) -> int:
        return self.heights.shape[1]

    @property
    def outward_normal(self) -> np.ndarray:
        """Patch z in the base frame: out of the chest, toward the robot."""
        return self.rotation[:, 2]

    def to_patch(self, point: np.ndarray) -> np.ndarray:
        return self.rotation.T @ (np.asarray(point, float) - self.center)

    def elevation(self, x: float, y: float) -> float:
        """Bilinear elevation at patch (x, y), clamped to the grid (MuJoCo's interpolation).

        Plain floats: the approach limiter asks for it every cycle."""
        rx, ry = self.half_extent
        h = self._h
        nrow, ncol = len(h), len(h[0])
        fx = min(max((x + rx) / (2 * rx) * (ncol - 1), 0.0), ncol - 1.000001)
        fy = min(max((y + ry) / (2 * ry) * (nrow - 1), 0.0), nrow - 1.000001)
        j, i = int(fx), int(fy)
        tx, ty = fx - j, fy - i
        row0, row1 = h[i], h[i + 1]
        return (1 - ty) * ((1 - tx) * row0[j] + tx * row0[j + 1]) + ty * (
            (1 - tx) * row1[j] + tx * row1[j + 1]
        )

    def surface_point(self, x: float, y: float) -> np.ndarray:
        """The skin point at patch (x, y), in the base frame."""
        return self.center + self.rotation @ np.array([x, y, self.elevation(x, y)])

    def distance(self, point: np.ndarray) -> float:
        """Height of a base-frame point above the skin along the patch normal (< 0: inside).

        An approximation of the Euclidean distance, exact on the flat central chest; the
        approach-speed limiter only needs it to slow down in time.
        """
        x, y, z = self._local(point)
        return z - self.elevation(x, y)

    def normal_below(self, point: np.ndarray) -> np.ndarray:
        """Outward skin normal (base frame) under a base-frame point: the gradient of the
        grid cell below it, in floats (the approach limiter asks every cycle)."""
        x, y, _ = self._local(point)
        rx, ry = self.half_extent
        h = self._h
        nrow, ncol = len(h), len(h[0])
        sx, sy = (ncol - 1) / (2 * rx), (nrow - 1) / (2 * ry)
        fx = min(max((x + rx) * sx, 0.0), ncol - 1.000001)
        fy = min(max((y + ry) * sy, 0.0), nrow - 1.000001)
        j, i = int(fx), int(fy)
        tx, ty = fx - j, fy - i
        h00, h01 = h[i][j], h[i][j + 1]
        h10, h11 = h[i + 1][j], h[i + 1][j + 1]
        gx = ((1 - ty) * (h01 - h00) + ty * (h11 - h10)) * sx
        gy = ((1 - tx) * (h10 - h00) + tx * (h11 - h01)) * sy
        k = 1.0 / math.sqrt(gx * gx + gy * gy + 1.0)
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._r
        return np.array(
            [
                (-gx * r00 - gy * r01 + r02) * k,
                (-gx * r10 - gy * r11 + r12) * k,
                (-gx * r20 - gy * r21 + r22) * k,
            ]
        )

    def _local(self, point: np.ndarray) -> tuple[float, float, float]:
        """Patch coordinates of a base-frame point, in floats."""
        cx, cy, cz = self._c
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._r
        px, py, pz = point.tolist() if isinstance(point, np.ndarray) else point
        px, py, pz = px - cx, py - cy, pz - cz
        return (
            r00 * px + r10 * py + r20 * pz,
            r01 * px + r11 * py + r21 * pz,
            r02 * px + r12 * py + r22 * pz,
        )

    def surface_normal(self, x: float, y: float, step: float = 0.003) -> np.ndarray:
        """Outward unit normal of the skin at patch (x, y), in the base frame."""
        dhdx = (self.elevation(x + step, y) - self.elevation(x - step, y)) / (2 * step)
        dhdy = (self.elevation(x, y + step) - self.elevation(x, y - step)) / (2 * step)
        normal = np.array([-dhdx, -dhdy, 1.0])
        return self.rotation @ (normal / np.linalg.norm(normal))

    def grid(self) -> tuple[np.ndarray, np.ndarray]:
        rx, ry = self.half_extent
        return np.linspace(-rx, rx, self.ncol), np.linspace(-ry, ry, self.nrow)


@dataclass(frozen=True)
class ChestShape:
    """An analytic adult chest: elliptic torso cross-section, barrel curvature top to bottom,
    a shallow sternal groove (so the default is non-convex, like a real chest).

    Sizes are those of an average adult male (chest width ~34 cm, depth ~22 cm).
    """

    half_width: float = 0.17
    half_depth: float = 0.11
    barrel: float = 3.0
    """Relative loss of depth per m² of height away from the chest centre."""
    groove_depth: float = 0.004
    groove_width: float = 0.015
    front_x: float = 0.95
    """Base-frame x of the most anterior point. At 0.95 m the elbow works near 90° (about 70°
    pressed, 95° at home), mid-range, not folded against its 120° limit."""
    center_z: float = 0.40
    """Base-frame height of the chest centre (nipple line ~1.3 m above a 0.9 m pedestal)."""

    def front_depth(self, lateral: np.ndarray, vertical: np.ndarray) -> np.ndarray:
        """Distance in front of the torso axis, at lateral (base y) and vertical offsets."""
        ratio = np.clip(lateral / self.half_width, -0.999, 0.999)
        depth = self.half_depth * (1.0 - self.barrel * vertical**2) * np.sqrt(1.0 - ratio**2)
        groove = self.groove_depth * np.exp(-0.5 * (lateral / self.groove_width) ** 2)
        return depth - groove


def default_chest_surface(
    shape: ChestShape | None = None,
    half_extent: tuple[float, float] = (0.15, 0.22),
    resolution: float = 0.004,
) -> HeightField:
    """The built-in patient: the anterior chest of `shape`, facing the robot (−x)."""
    shape = shape or ChestShape()
    rx, ry = half_extent
    ncol = round(2 * rx / resolution) + 1
    nrow = round(2 * ry / resolution) + 1
    px, py = np.linspace(-rx, rx, ncol), np.linspace(-ry, ry, nrow)
    gx, gy = np.meshgrid(px, py)
    axis_x = shape.front_x + shape.half_depth
    center = np.array([axis_x, 0.0, shape.center_z])
    # patch x = −base y, patch y = base z − centre, elevation = axis_x − base x = depth
    heights = shape.front_depth(-gx, gy)
    return HeightField(center, FACING_ROBOT_ROTATION.copy(), (rx, ry), heights)


def heightfield_from_mesh(
    vertices: np.ndarray,
    faces: np.ndarray,
    rotation: np.ndarray = FACING_ROBOT_ROTATION,
    center: np.ndarray | None = None,
    half_extent: tuple[float, float] | None = None,
    resolution: float = 0.004,
    base_thickness: float = 0.05,
) -> HeightField:
    """Height field of a skin triangle mesh (base frame) as seen from the robot.

    Each grid node takes the elevation of the outermost triangle above it (a z-buffer
    along the patch normal), so folds hidden behind the front surface are ignored, which
    is what a probe approaching from the robot side can reach. Without `center` and
    `half_extent` the patch spans the mesh's extent in the patch plane and its z origin is
    at the mesh's rearmost point. Nodes no triangle covers get the lowest elevation.
    """
    vertices = np.asarray(vertices, float)
    faces = np.asarray(faces, np.int64)
    rotation = np.asarray(rotation, float)
    local = vertices @ rotation  # rows: Rᵀ v
    if center is None:
        lo, hi = local.min(axis=0), local.max(axis=0)
        mid = 0.5 * (lo + hi)
        center_local = np.array([mid[0], mid[1], lo[2]])
        center = rotation @ center_local
        if half_extent is None:
            half_extent = (0.5 * (hi[0] - lo[0]), 0.5 * (hi[1] - lo[1]))
    center = np.asarray(center, float)
    if half_extent is None:
        raise ValueError("half_extent is required when center is given")
    local = (vertices - center) @ rotation
    rx, ry = half_extent
    ncol = round(2 * rx / resolution) + 1
    nrow = round(2 * ry / resolution) + 1
    heights = _rasterise_max(local, faces, rx, ry, nrow, ncol)
    covered = np.isfinite(heights)
    if not covered.any():
        raise ValueError("no triangle of the mesh lies over the patch")
    heights = np.where(covered, heights, heights[covered].min())
    return HeightField(center, rotation.copy(), (rx, ry), heights, base_thickness)


def _rasterise_max(
    local: np.ndarray, faces: np.ndarray, rx: float, ry: float, nrow: int, ncol: int
) -> np.ndarray:
    """Z-buffer of the triangles (patch coordinates) on the grid, keeping the largest z."""
    heights = np.full((nrow, ncol), -np.inf)
    dx, dy = 2 * rx / (ncol - 1), 2 * ry / (nrow - 1)
    tri = local[faces]  # (F, 3, 3)
    cols = (tri[:, :, 0] + rx) / dx
    rows = (tri[:, :, 1] + ry) / dy
    j0 = np.clip(np.ceil(cols.min(axis=1)), 0, ncol - 1).astype(int)
    j1 = np.clip(np.floor(cols.max(axis=1)), 0, ncol - 1).astype(int)
    i0 = np.clip(np.ceil(rows.min(axis=1)), 0, nrow - 1).astype(int)
    i1 = np.clip(np.floor(rows.max(axis=1)), 0, nrow - 1).astype(int)
    inside = (
        (cols.max(axis=1) >= 0)
        & (cols.min(axis=1) <= ncol - 1)
        & (rows.max(axis=1) >= 0)
        & (rows.min(axis=1) <= nrow - 1)
        & (j1 >= j0)
        & (i1 >= i0)
    )
    for f in np.flatnonzero(inside):
        (x0, y0, z0), (x1, y1, z1), (x2, y2, z2) = tri[f]
        det = (y1 - y2) * (x0 - x2) + (x2 - x1) * (y0 - y2)
        if abs(det) < 1e-14:
            continue
        jj = np.arange(j0[f], j1[f] + 1)
        ii = np.arange(i0[f], i1[f] + 1)
        gx = -rx + jj * dx
        gy = -ry + ii * dy
        px, py = np.meshgrid(gx, gy)
        w0 = ((y1 - y2) * (px - x2) + (x2 - x1) * (py - y2)) / det
        w1 = ((y2 - y0) * (px - x2) + (x0 - x2) * (py - y2)) / det
        w2 = 1.0 - w0 - w1
        ok = (w0 >= -1e-9) & (w1 >= -1e-9) & (w2 >= -1e-9)
        if not ok.any():
            continue
        z = w0 * z0 + w1 * z1 + w2 * z2
        block = heights[i0[f] : i1[f] + 1, j0[f] : j1[f] + 1]
        np.maximum(block, np.where(ok, z, -np.inf), out=block)
    return heights


def chest_mesh(
    shape: ChestShape | None = None, lateral: int = 60, vertical: int = 80
) -> tuple[np.ndarray, np.ndarray]:
    """A triangle mesh of the analytic chest front (base frame), for tests and demos."""
    shape = shape or ChestShape()
    ys = np.linspace(-0.16, 0.16, lateral)
    zs = np.linspace(-0.24, 0.24, vertical)
    gy, gz = np.meshgrid(ys, zs)
    depth = shape.front_depth(gy, gz)
    axis_x = shape.front_x + shape.half_depth
    vertices = np.stack([axis_x - depth, gy, shape.center_z + gz], axis=-1).reshape(-1, 3)
    idx = np.arange(lateral * vertical).reshape(vertical, lateral)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    return vertices, faces
