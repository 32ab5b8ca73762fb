"""Which points lie deep inside a tube, and which way is out: a voxel map built once.

Near the surface the fixture knows inside/outside exactly from the nearest feature's
pseudonormal. Farther than the look-up radius from every triangle it sees no triangle, so it
asks this map: voxel centres are classified by ray parity along z (exact away from the
surface), and each inside voxel stores the direction to the nearest outside voxel, so the
inside-tube policy can forbid motion that deepens the penetration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

_JITTER = (0.1234567, 0.2718281, 0.0)
"""Grid offset (in voxels) so that column rays do not hit mesh edges exactly."""


@dataclass(frozen=True)
class TubeInterior:
    origin: np.ndarray  # (3,)
    voxel: float
    shape: tuple[int, int, int]
    inside_id: np.ndarray  # (nx,ny,nz) int32 flattened: -1 outside, else row of exit_dir
    exit_dir: np.ndarray  # (n_inside, 3) unit

    @classmethod
    def build(cls, corners: np.ndarray, voxel: float) -> TubeInterior:
        if len(corners) == 0:
            return cls(np.zeros(3), voxel, (1, 1, 1), np.full(1, -1, np.int32), np.zeros((0, 3)))
        lo = corners.reshape(-1, 3).min(axis=0)
        hi = corners.reshape(-1, 3).max(axis=0)
        origin = lo - voxel * (2.0 - np.asarray(_JITTER))
        shape = np.floor((hi - origin) / voxel).astype(np.int64) + 3
        nx, ny, nz = (int(s) for s in shape)
        inside = np.zeros((nx, ny, nz), dtype=bool)
        # Columns whose centre (x, y) falls in each triangle's xy projection.
        p = (corners[:, :, :2] - origin[:2]) / voxel - 0.5  # column-centre units
        zc = corners[:, :, 2]
        cmin = np.ceil(p.min(axis=1)).astype(np.int64)
        cmax = np.floor(p.max(axis=1)).astype(np.int64)
        span = np.maximum(cmax - cmin + 1, 0)
        cnt = span[:, 0] * span[:, 1]
        tri = np.repeat(np.arange(len(corners)), cnt)
        first = np.concatenate([[0], np.cumsum(cnt)[:-1]])
        k = np.arange(int(cnt.sum())) - np.repeat(first, cnt)
        ci = cmin[tri, 0] + k // np.maximum(span[tri, 1], 1)
        cj = cmin[tri, 1] + k % np.maximum(span[tri, 1], 1)
        a, b, c = p[tri, 0], p[tri, 1], p[tri, 2]
        q = np.stack([ci, cj], axis=1).astype(np.float64)

        def edge(u: np.ndarray, w: np.ndarray) -> np.ndarray:
            du, dq = w - u, q - u
            return du[:, 0] * dq[:, 1] - du[:, 1] * dq[:, 0]

        w0, w1, w2 = edge(b, c), edge(c, a), edge(a, b)
        area = w0 + w1 + w2
        ok = (np.abs(area) > 1e-300) & (
            ((w0 >= 0) & (w1 >= 0) & (w2 >= 0)) | ((w0 <= 0) & (w1 <= 0) & (w2 <= 0))
        )
        tri, ci, cj = tri[ok], ci[ok], cj[ok]
        w0, w1, w2, area = w0[ok], w1[ok], w2[ok], area[ok]
        zhit = (w0 * zc[tri, 0] + w1 * zc[tri, 1] + w2 * zc[tri, 2]) / area
        col = ci * ny + cj
        order = np.lexsort((zhit, col))
        col, zhit = col[order], zhit[order]
        # Pair successive crossings of each column: (z0, z1), (z2, z3), ... inside.
        _, start, count = np.unique(col, return_index=True, return_counts=True)
        even = count % 2 == 0  # odd counts are degenerate rays: leave the column empty
        rank = np.arange(len(col)) - np.repeat(start, count)
        keep = np.repeat(even, count) & (rank % 2 == 0)
        idx = np.nonzero(keep)[0]
        z_in = (zhit[idx] - origin[2]) / voxel - 0.5
        z_out = (zhit[idx + 1] - origin[2]) / voxel - 0.5
        k0 = np.ceil(z_in).astype(np.int64)
        k1 = np.floor(z_out).astype(np.int64)
        n = np.maximum(k1 - k0 + 1, 0)
        cc = np.repeat(col[idx], n)
        kk = np.repeat(k0, n) + (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n))
        flat = inside.reshape(-1)
        flat[cc * nz + kk] = True
        # Nearest outside voxel of every inside voxel -> exit direction.
        _, ind = ndimage.distance_transform_edt(inside, return_indices=True)
        ins = np.nonzero(flat)[0]
        here = np.stack(np.unravel_index(ins, inside.shape), axis=1)
        there = ind.reshape(3, -1)[:, ins].T
        d = (there - here).astype(np.float64)
        d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
        inside_id = np.full(flat.shape, -1, np.int32)
        inside_id[ins] = np.arange(len(ins), dtype=np.int32)
        return cls(origin, float(voxel), (nx, ny, nz), inside_id, d)

    def exit_direction(self, x: float, y: float, z: float) -> tuple[float, float, float] | None:
        """Unit direction out of the tube if the point's voxel is inside, else None."""
        o = self.origin
        inv = 1.0 / self.voxel
        i = math.floor((x - o[0]) * inv)
        j = math.floor((y - o[1]) * inv)
        k = math.floor((z - o[2]) * inv)
        nx, ny, nz = self.shape
        if i < 0 or j < 0 or k < 0 or i >= nx or j >= ny or k >= nz:
            return None
        r = int(self.inside_id[(i * ny + j) * nz + k])
        if r < 0:
            return None
        d = self.exit_dir[r]
        return (float(d[0]), float(d[1]), float(d[2]))
