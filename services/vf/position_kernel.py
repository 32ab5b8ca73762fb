"""The position fixture's per-cycle constraint gathering, compiled (numba).

The same local approximation as `PositionFixture` documents (Li et al. 2020: closest
feature per candidate triangle, Conditions 1-3, probe-radius offset), evaluated from the
precomputed `PositionTables` in one loop over the candidate triangles. In numpy this was
about 40 array calls of 1.5-4 µs each whatever their size; here it is one call whose cost
is proportional to the candidates of one grid cell, so the step stays far inside the 1 ms
cycle and does not grow with the mesh size.

`gather_rows` is pure: tables and the position in, rows written into caller-owned buffers.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_INF = math.inf


@njit(cache=True, nogil=True)
def _cell(x: float, y: float, z: float, ox: float, oy: float, oz: float, inv: float,
          nx: int, ny: int, nz: int) -> int:  # fmt: skip
    """Linear index of the grid cell holding the point, −1 outside the grid."""
    i = math.floor((x - ox) * inv)
    j = math.floor((y - oy) * inv)
    k = math.floor((z - oz) * inv)
    if i < 0 or j < 0 or k < 0 or i >= nx or j >= ny or k >= nz:
        return -1
    return (i * ny + j) * nz + k


@njit(cache=True, nogil=True)
def gather_rows(
    x: float,
    y: float,
    z: float,  # probe centre (base frame)
    grid: np.ndarray,  # (7,) triangle grid: origin xyz, 1/cell, shape xyz
    starts: np.ndarray,  # (cells+1,) int64
    entries: np.ndarray,  # int32 triangle ids grouped by cell
    voxels: np.ndarray,  # (7,) interior voxel map: origin xyz, 1/voxel, shape xyz
    inside_id: np.ndarray,  # int32 per voxel: −1 outside, else row of the exit direction
    table_origin: np.ndarray,  # (3,) origin the affine tables are written about
    sphere: np.ndarray,  # (T,4)
    affine: np.ndarray,  # (T,64)
    cp: np.ndarray,  # (T*7,12)
    conv7: np.ndarray,  # (T*7,) bool
    face_rib: np.ndarray,  # (T,) int32
    reach: float,
    probe_radius: float,
    prefilter_above: int,
    step_x: float,
    step_y: float,
    step_z: float,  # the step the operator asks for (for the feasibility test)
    out_a: np.ndarray,  # (>= cell size, 3)
    out_b: np.ndarray,  # (>= cell size,)
    out_rib: np.ndarray,  # (>= cell size,) int32
) -> tuple[int, int, int, float, float, float, int]:
    """Fill the constraint rows n·Δx ≥ b at the probe centre; returns (rows, nearest
    triangle or −1, its closest feature 0-6, distance to it, min over rows of n·step − b,
    max b, the voxel map's exit-direction row at the centre or −1 = outside)."""
    vc = _cell(x, y, z, voxels[0], voxels[1], voxels[2], voxels[3], int(voxels[4]),
               int(voxels[5]), int(voxels[6]))  # fmt: skip
    voxel_row = -1 if vc < 0 else int(inside_id[vc])
    c = _cell(x, y, z, grid[0], grid[1], grid[2], grid[3], int(grid[4]), int(grid[5]),
              int(grid[6]))  # fmt: skip
    if c < 0:
        return 0, -1, 0, _INF, _INF, -_INF, voxel_row
    cand = entries[starts[c] : starts[c + 1]]
    prefilter = cand.shape[0] > prefilter_above
    px, py, pz = x - table_origin[0], y - table_origin[1], z - table_origin[2]
    xx = px * px + py * py + pz * pz
    reach2 = reach * reach - xx
    probe_radius2 = probe_radius * probe_radius
    best_d2 = _INF
    best_t = -1
    best_f = 0
    n = 0
    min_slack = _INF
    max_b = -_INF
    lt = np.empty(16)
    for c in range(cand.shape[0]):
        t = cand[c]
        if prefilter:
            s = sphere[t, 0] * px + sphere[t, 1] * py + sphere[t, 2] * pz + sphere[t, 3]
            if s > -xx:
                continue
        for r in range(16):
            o = 4 * r
            lt[r] = (affine[t, o] * px + affine[t, o + 1] * py + affine[t, o + 2] * pz
                     + affine[t, o + 3])  # fmt: skip
        h = lt[3]
        # candidates in the order face, edges 0-2, vertices 0-2 (first minimum wins)
        if min(lt[0], lt[1], lt[2]) >= 0.0:
            d2 = h * h - xx
        else:
            d2 = _INF
        f = 0
        for j in range(3):
            tau = lt[4 + j]
            if abs(tau) < 0.5:
                e = lt[13 + j] - tau * lt[7 + j]
                if e < d2:
                    d2 = e
                    f = 1 + j
        for j in range(3):
            e = lt[10 + j]
            if e < d2:
                d2 = e
                f = 4 + j
        if d2 < best_d2:
            best_d2 = d2
            best_t = t
            best_f = f
        idx = t * 7 + f
        conv = conv7[idx]
        if d2 <= reach2 and (conv or h >= 0.0):
            # Condition 2: plane through the convex feature; Conditions 1 and 3: the face.
            # A Condition-3 face plane nearer than the probe radius while the feature itself
            # is not (d ≥ r > |h|) is not this surface's local shape: at a saddle vertex or
            # a barely concave edge the face's plane cuts into free space, and the probe,
            # legitimately outside, would find itself violating it. The feature's plane
            # (normal x − CP) holds there instead, as for a convex feature.
            if conv or (f != 0 and abs(h) < probe_radius and d2 + xx >= probe_radius2):
                ridx = idx
            else:
                ridx = t * 7
            vx = cp[ridx, 0] * px + cp[ridx, 1] * py + cp[ridx, 2] * pz + cp[ridx, 3]
            vy = cp[ridx, 4] * px + cp[ridx, 5] * py + cp[ridx, 6] * pz + cp[ridx, 7]
            vz = cp[ridx, 8] * px + cp[ridx, 9] * py + cp[ridx, 10] * pz + cp[ridx, 11]
            dist = math.sqrt(vx * vx + vy * vy + vz * vz)
            if dist < 1e-12:
                dist = 1e-12
            ax, ay, az = vx / dist, vy / dist, vz / dist
            b = probe_radius - dist
            out_a[n, 0] = ax
            out_a[n, 1] = ay
            out_a[n, 2] = az
            out_b[n] = b
            out_rib[n] = face_rib[t]
            slack = ax * step_x + ay * step_y + az * step_z - b
            if slack < min_slack:
                min_slack = slack
            if b > max_b:
                max_b = b
            n += 1
    d0 = math.sqrt(max(best_d2 + xx, 0.0)) if best_t >= 0 else _INF
    return n, best_t, best_f, d0, min_slack, max_b, voxel_row


@njit(cache=True, nogil=True)
def keep_most_constraining(
    out_a: np.ndarray, out_b: np.ndarray, out_rib: np.ndarray, n: int, keep: int
) -> int:
    """Move the `keep` rows with the largest b to the front (the QP's row budget)."""
    if n <= keep:
        return n
    order = np.argsort(-out_b[:n])[:keep]
    a = out_a[order].copy()
    b = out_b[order].copy()
    r = out_rib[order].copy()
    out_a[:keep] = a
    out_b[:keep] = b
    out_rib[:keep] = r
    return keep


@njit(cache=True, nogil=True)
def tight_rows(
    a: np.ndarray, b: np.ndarray, m: int, z0: float, z1: float, z2: float, tol: float,
    out_idx: np.ndarray,
) -> int:  # fmt: skip
    """Indices of the rows the solution z lies on (a·z − b ≤ tol): the active ribs."""
    k = 0
    for i in range(m):
        if a[i, 0] * z0 + a[i, 1] * z1 + a[i, 2] * z2 - b[i] <= tol:
            out_idx[k] = i
            k += 1
    return k


@njit(cache=True, nogil=True)
def apply_inside_policy(
    out_a: np.ndarray, out_b: np.ndarray, out_rib: np.ndarray, n: int, nearest_rib: int,
    gx: float, gy: float, gz: float, beta: float, step_x: float, step_y: float, step_z: float,
) -> tuple[int, float, float]:  # fmt: skip
    """The inside-tube policy on the gathered rows, in place: drop the penetrated tube's rows
    and every violated one, then append the escape pyramid about the outward direction g
    (four rows m·Δx ≥ 0, each m at `beta` from g toward ±t, ±u with t, u ⊥ g): every
    allowed step reduces the penetration to first order by at least sin(beta)·|Δx|, more
    than the second-order deepening of sliding along a convex tube's inside; Δx = 0 stays
    allowed, so nothing moves unless the operator does (never a trap). Returns (rows,
    min slack of the step, max b); the buffers need 4 spare rows."""
    m = 0
    for i in range(n):
        if out_b[i] <= 0.0 and out_rib[i] != nearest_rib:
            out_a[m, 0], out_a[m, 1], out_a[m, 2] = out_a[i, 0], out_a[i, 1], out_a[i, 2]
            out_b[m] = out_b[i]
            out_rib[m] = out_rib[i]
            m += 1
    if abs(gx) < 0.9:
        tx, ty, tz = 0.0, gz, -gy  # g × e_x
    else:
        tx, ty, tz = -gz, 0.0, gx  # g × e_y
    tn = math.sqrt(tx * tx + ty * ty + tz * tz)
    tx, ty, tz = tx / tn, ty / tn, tz / tn
    ux, uy, uz = gy * tz - gz * ty, gz * tx - gx * tz, gx * ty - gy * tx
    c, s = math.cos(beta), math.sin(beta)
    for sign in (-1.0, 1.0):
        for wx, wy, wz in ((tx, ty, tz), (ux, uy, uz)):
            out_a[m, 0] = c * gx + sign * s * wx
            out_a[m, 1] = c * gy + sign * s * wy
            out_a[m, 2] = c * gz + sign * s * wz
            out_b[m] = 0.0
            out_rib[m] = nearest_rib
            m += 1
    min_slack = math.inf
    max_b = -math.inf
    for i in range(m):
        sl = out_a[i, 0] * step_x + out_a[i, 1] * step_y + out_a[i, 2] * step_z - out_b[i]
        min_slack = min(min_slack, sl)
        max_b = max(max_b, out_b[i])
    return m, min_slack, max_b


def warm_up() -> None:
    """Compile (or load from numba's cache) before any 1 kHz loop calls these."""
    a = np.zeros((2, 3))
    b = np.zeros(2)
    r = np.zeros(2, np.int32)
    box = np.array((0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0))
    gather_rows(0.5, 0.5, 0.5, box, np.array((0, 1)), np.zeros(1, np.int32), box,
                np.full(1, -1, np.int32), np.zeros(3), np.zeros((1, 4)), np.zeros((1, 64)),
                np.zeros((7, 12)), np.zeros(7, np.bool_), np.zeros(1, np.int32), 1.0, 0.002, 0,
                0.0, 0.0, 0.0, a, b, r)  # fmt: skip
    keep_most_constraining(a, b, r, 2, 1)
    tight_rows(a, b, 2, 0.0, 0.0, 0.0, 1e-6, np.zeros(2, np.int64))
    big_a, big_b, big_r = np.zeros((6, 3)), np.zeros(6), np.zeros(6, np.int32)
    apply_inside_policy(big_a, big_b, big_r, 1, 0, 0.0, 0.0, 1.0, 0.5, 0.0, 0.0, 0.0)
