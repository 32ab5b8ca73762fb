"""Skin under the TCP: mean outward normal and mean rib direction of the ~30 skin triangles
around it, and the distance to the skin, in constant time per cycle.

Built once: on the nodes of a 1 cm lattice near the skin, the means over the k = 30 skin
faces nearest each node (and the signed distance to the nearest face's plane); per cycle the
fixture interpolates trilinearly between the 8 nodes around the TCP: a few microseconds of
plain-float arithmetic instead of a k-nearest search. The 30-face neighbourhood spans
centimetres, so 1 cm interpolation of it changes it by far less than the Slerp filter does.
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
    node_row: np.ndarray  # (n_nodes,) int32 row of `values`; row 0 (all zero): far node
    values: np.ndarray  # (1 + n_rows, 8): mean normal, mean rib direction, distance, 1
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
        cell: float = 0.01,
        reach: float = 0.06,
    ) -> SkinNeighbourhood:
        v = np.asarray(vertices, np.float64)
        f = np.asarray(faces, np.int64)
        nrm = np.asarray(normals, np.float64)
        rib = np.asarray(rib_direction, np.float64)
        cen = v[f].mean(axis=1)
        k = max(1, min(k, len(cen)))
        origin = cen.min(axis=0) - reach - cell
        shape = np.floor((cen.max(axis=0) + reach + cell - origin) / cell).astype(np.int64) + 2
        g = np.stack(np.meshgrid(*[np.arange(s) for s in shape], indexing="ij"), -1)
        nodes = origin + g.reshape(-1, 3) * cell
        tree = cKDTree(cen)
        d0, _ = tree.query(nodes, k=1)
        near = d0 <= reach + cell * math.sqrt(3.0)
        node_row = np.zeros(len(nodes), np.int32)
        node_row[near] = np.arange(1, int(near.sum()) + 1, dtype=np.int32)
        _, idx = tree.query(nodes[near], k=k)
        idx = np.asarray(idx).reshape(-1, k)
        i0 = idx[:, 0]
        dist = np.einsum("ij,ij->i", nodes[near] - cen[i0], nrm[i0])
        values = np.concatenate(
            [nrm[idx].mean(axis=1), rib[idx].mean(axis=1), dist[:, None], np.ones((len(i0), 1))],
            axis=1,
        )
        values = np.concatenate([np.zeros((1, 8)), values])  # row 0: far node, weight 0
        return cls(origin, float(cell), tuple(int(s) for s in shape), node_row, values, k,
                   float(reach))  # fmt: skip

    def query(
        self, x: tuple[float, float, float]
    ) -> tuple[tuple[float, float, float], tuple[float, float, float], float] | None:
        """(mean outward normal, mean rib direction, signed distance to the skin) at x,
        None farther than `reach` from the skin."""
        o = self.origin
        inv = 1.0 / self.cell
        fx, fy, fz = (x[0] - o[0]) * inv, (x[1] - o[1]) * inv, (x[2] - o[2]) * inv
        i, j, kk = math.floor(fx), math.floor(fy), math.floor(fz)
        nx, ny, nz = self.shape
        if i < 0 or j < 0 or kk < 0 or i >= nx - 1 or j >= ny - 1 or kk >= nz - 1:
            return None
        tx, ty, tz = fx - i, fy - j, fz - kk
        base = (i * ny + j) * nz + kk
        rows = self.node_row.take(
            (base, base + 1, base + nz, base + nz + 1, base + ny * nz, base + ny * nz + 1,
             base + ny * nz + nz, base + ny * nz + nz + 1)
        )  # fmt: skip
        ux, uy, uz = 1.0 - tx, 1.0 - ty, 1.0 - tz
        w = np.array(
            (ux * uy * uz, ux * uy * tz, ux * ty * uz, ux * ty * tz,
             tx * uy * uz, tx * uy * tz, tx * ty * uz, tx * ty * tz)
        )  # fmt: skip
        acc = (w @ self.values.take(rows, axis=0)).tolist()
        wsum = acc[7]
        if wsum <= 1e-12:
            return None
        s = 1.0 / wsum
        return (
            (acc[0] * s, acc[1] * s, acc[2] * s),
            (acc[3] * s, acc[4] * s, acc[5] * s),
            acc[6] * s,
        )
