"""Uniform grid over the tube triangles, built once, answering "which triangles may lie
within the look-up radius of x" with one cell read.

Each triangle is registered in every cell that its bounding box, inflated by the look-up
radius, overlaps; so the query is a single cell (no neighbour walk) and its cost depends on
the local triangle density only, not on the mesh size. Stored CSR-style in plain arrays
(`starts`, `entries`) so it pickles and ships between processes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TriangleIndex:
    origin: np.ndarray  # (3,) corner of cell (0,0,0)
    cell: float
    shape: tuple[int, int, int]
    starts: np.ndarray  # (n_cells + 1,) int64
    entries: np.ndarray  # triangle ids, grouped by cell, int32
    radius: float
    """Inflation: every triangle within this distance of a point in the cell is listed."""
    max_count: int
    """Most triangles listed in one cell (sizes the fixture's work arrays)."""

    @classmethod
    def build(cls, corners: np.ndarray, radius: float, cell: float) -> TriangleIndex:
        """corners: (T,3,3) triangle vertices."""
        t = len(corners)
        if t == 0:
            return cls(np.zeros(3), cell, (1, 1, 1), np.zeros(2, np.int64), np.zeros(0, np.int32),
                       radius, 0)  # fmt: skip
        lo_pt = corners.min(axis=1) - radius
        hi_pt = corners.max(axis=1) + radius
        origin = lo_pt.min(axis=0) - cell
        shape = np.floor((hi_pt.max(axis=0) - origin) / cell).astype(np.int64) + 2
        lo = np.floor((lo_pt - origin) / cell).astype(np.int64)
        hi = np.floor((hi_pt - origin) / cell).astype(np.int64)
        span = hi - lo + 1  # (T,3)
        cnt = span.prod(axis=1)
        tri = np.repeat(np.arange(t, dtype=np.int64), cnt)
        first = np.concatenate([[0], np.cumsum(cnt)[:-1]])
        k = np.arange(int(cnt.sum()), dtype=np.int64) - np.repeat(first, cnt)
        syz = span[tri, 1] * span[tri, 2]
        ix = lo[tri, 0] + k // syz
        rem = k % syz
        iy = lo[tri, 1] + rem // span[tri, 2]
        iz = lo[tri, 2] + rem % span[tri, 2]
        lin = (ix * shape[1] + iy) * shape[2] + iz
        order = np.argsort(lin, kind="stable")
        n_cells = int(shape.prod())
        counts = np.bincount(lin, minlength=n_cells)
        starts = np.zeros(n_cells + 1, np.int64)
        np.cumsum(counts, out=starts[1:])
        return cls(
            origin=origin,
            cell=float(cell),
            shape=(int(shape[0]), int(shape[1]), int(shape[2])),
            starts=starts,
            entries=tri[order].astype(np.int32),
            radius=float(radius),
            max_count=int(counts.max()),
        )

    def cell_of(self, x: float, y: float, z: float) -> int:
        """Linear cell index of a point, or -1 outside the grid (= no triangle near)."""
        o = self.origin
        inv = 1.0 / self.cell
        i = math.floor((x - o[0]) * inv)
        j = math.floor((y - o[1]) * inv)
        k = math.floor((z - o[2]) * inv)
        nx, ny, nz = self.shape
        if i < 0 or j < 0 or k < 0 or i >= nx or j >= ny or k >= nz:
            return -1
        return (i * ny + j) * nz + k

    def query(self, x: float, y: float, z: float) -> np.ndarray:
        """Triangle ids possibly within `radius` of the point (a view, no copy)."""
        c = self.cell_of(x, y, z)
        if c < 0:
            return self.entries[:0]
        return self.entries[self.starts[c] : self.starts[c + 1]]
