"""The ~30 skin triangles around the TCP: mean outward normal, mean rib direction, distance.

Built once: a grid of cells (2 cm) near the skin, each listing the K skin faces nearest to
its centre (K = 4 × 30 by default, enough to contain the 30 nearest to any point of the
cell). Per cycle one row read, one partial sort of K distances, two sums.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class SkinNeighbourhood:
    origin: np.ndarray
    cell: float
    shape: tuple[int, int, int]
    cell_row: np.ndarray  # (n_cells,) int32, -1: farther than `reach` from the skin
    candidates: np.ndarray  # (n_rows, K) int32 face ids
    centroids: np.ndarray  # (F,3)
    normal_rib: np.ndarray  # (F,6): outward unit normal, rib direction
    k: int
    reach: float

    @classmethod
    def build(
        cls,
        vertices: np.ndarray,
        faces: np.ndarray,
        normals: np.ndarray,
        rib_direction: np.ndarray,
        *,
        k: int = 30,
        per_cell: int = 120,
        cell: float = 0.02,
        reach: float = 0.06,
    ) -> SkinNeighbourhood:
        v = np.asarray(vertices, np.float64)
        f = np.asarray(faces, np.int64)
        cen = v[f].mean(axis=1)
        per_cell = min(per_cell, len(cen))
        k = min(k, per_cell)
        origin = cen.min(axis=0) - reach
        shape = np.floor((cen.max(axis=0) + reach - origin) / cell).astype(np.int64) + 1
        g = np.stack(np.meshgrid(*[np.arange(s) for s in shape], indexing="ij"), -1)
        centres = origin + (g.reshape(-1, 3) + 0.5) * cell
        tree = cKDTree(cen)
        d0, _ = tree.query(centres, k=1)
        near = d0 <= reach + cell * math.sqrt(3.0) / 2.0
        cell_row = np.full(len(centres), -1, np.int32)
        cell_row[near] = np.arange(int(near.sum()), dtype=np.int32)
        _, cand = tree.query(centres[near], k=per_cell)
        cand = np.asarray(cand, np.int32).reshape(-1, per_cell)
        nr = np.concatenate(
            [np.asarray(normals, np.float64), np.asarray(rib_direction, np.float64)], axis=1
        )
        return cls(origin, float(cell), tuple(int(s) for s in shape), cell_row, cand, cen, nr, k,
                   float(reach))  # fmt: skip

    def query(
        self, x: tuple[float, float, float]
    ) -> tuple[tuple[float, float, float], tuple[float, float, float], float] | None:
        """(mean outward normal, mean rib direction, signed distance to the nearest face) of
        the k faces nearest x; None farther than `reach` from the skin."""
        o = self.origin
        inv = 1.0 / self.cell
        i = math.floor((x[0] - o[0]) * inv)
        j = math.floor((x[1] - o[1]) * inv)
        kk = math.floor((x[2] - o[2]) * inv)
        nx, ny, nz = self.shape
        if i < 0 or j < 0 or kk < 0 or i >= nx or j >= ny or kk >= nz:
            return None
        row = int(self.cell_row[(i * ny + j) * nz + kk])
        if row < 0:
            return None
        cand = self.candidates[row]
        d = self.centroids[cand] - np.array(x)
        d2 = np.einsum("ij,ij->i", d, d)
        sel = cand[np.argpartition(d2, self.k - 1)[: self.k]] if self.k < len(cand) else cand
        s = self.normal_rib[sel].sum(axis=0)
        i0 = int(cand[d2.argmin()])
        c = self.centroids[i0]
        n0 = self.normal_rib[i0]
        dist = (x[0] - c[0]) * n0[0] + (x[1] - c[1]) * n0[1] + (x[2] - c[2]) * n0[2]
        return (
            (float(s[0]), float(s[1]), float(s[2])),
            (float(s[3]), float(s[4]), float(s[5])),
            float(dist),
        )
