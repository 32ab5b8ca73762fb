"""Forbidden-region fixture on the rib-tube meshes (unilateral, mesh based).

QP (paper, eq. 1): min ‖Δx − Δx_d‖ s.t. A Δx ≥ b, one half-space per relevant triangle,
built with Li et al. (2020)'s local approximation around x = the previous constrained
reference (the fixture integrates its own state, never the measured TCP):

* look-up sphere: everything the probe sphere (radius r) can touch in one bounded step,
  radius r + v_max·dt_max + margin; triangles come from a grid built once;
* per triangle the closest point CP to x:
  - CP inside the triangle and x on the positive side → face plane       (Condition 1)
  - CP on an edge/vertex that is convex → plane with normal x − CP         (Condition 2)
  - CP on a flat/concave edge or vertex and x on the positive side → face plane (Cond. 3),
    unless that plane is nearer than r while the feature itself is not (a saddle vertex or a
    barely concave edge of a twisted fitted tube, where the face's plane cuts into free
    space): then the feature's plane, as in Condition 2;
  each offset by r (probe sphere), i.e. n·(x + Δx − CP) ≥ r;
* the step is bounded (free / near the skin / while constrained), so a jump of the reference
  (clutch, loss burst) cannot tunnel: every triangle the step can reach is in the QP; a QP
  answer longer than the look-up sphere covers (the probe starts in violation of planes it
  must clear) is shortened along its direction, which keeps every row that holds now and
  reduces every violation, so nothing is held for good.

Inside-tube policy: if the probe penetrates deeper than `recovery_depth_m` (fixtures switched
on over a rib, new model swapped in), the rows of the penetrated tube are dropped and one row
g·Δx ≥ 0 (g = outward direction at the nearest feature, or the deep-inside map's exit
direction) forbids deepening; other tubes' satisfied rows stay. The operator can always move
out (sliding along the tube's inside is first-order neutral, outward is free): never a trap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from services.vf.params import VFParams
from services.vf.position_kernel import (
    apply_inside_policy,
    gather_rows,
    keep_most_constraining,
    tight_rows,
)
from services.vf.position_tables import PositionTables
from services.vf.qp_solver import QPSolver
from services.vf.triangle_index import TriangleIndex
from services.vf.tube_interior import TubeInterior
from services.vf.tube_topology import TubeTopology

_MM = 1000.0  # the QP is solved in millimetres: order-one numbers for every back end


@dataclass
class ConstraintRows:
    """The half-spaces A Δx ≥ b around x, and what the nearest feature says about x."""

    a: np.ndarray  # (k,3) unit normals
    b: np.ndarray  # (k,) metres
    rib: np.ndarray  # (k,) rib id per row
    signed_distance: float  # probe centre to the nearest tube surface (+ outside); inf: none
    outward: tuple[float, float, float]  # at the nearest feature
    nearest_rib: int


@dataclass
class PositionStep:
    position: tuple[float, float, float]
    active: bool
    active_ribs: tuple[int, ...]
    inside: bool
    rows: int
    failed: bool


_PREFILTER_ABOVE = 128
"""Cells with more candidates than this are first cut down by bounding spheres."""
_EMPTY_A = np.zeros((0, 3))
_EMPTY_B = np.zeros(0)
_EMPTY_I = np.zeros(0, dtype=np.int32)


class PositionFixture:
    def __init__(
        self,
        topology: TubeTopology,
        index: TriangleIndex,
        interior: TubeInterior,
        params: VFParams,
        solver: QPSolver,
        tables: PositionTables | None = None,
    ) -> None:
        self.params = params
        self.solver = solver
        self._index = index
        self._interior = interior
        self._topo = topology
        self._feat = topology.feat_id
        self._reach = params.lookup_radius_m
        self._origin = (float(index.origin[0]), float(index.origin[1]), float(index.origin[2]))
        if tables is None:  # tests build small meshes in place; the follower ships them
            tables = PositionTables.build(topology, index.origin, self._reach)
        self._sphere, self._affine, self._cp_affine = tables.sphere, tables.affine, tables.cp
        self._conv7 = tables.convex7
        self._face_rib = tables.face_rib
        size = max(index.max_count, 1) + 4  # + the inside policy's escape rows
        self._buf_a = np.zeros((size, 3))
        self._buf_b = np.zeros(size)
        self._buf_rib = np.zeros(size, np.int32)
        self._buf_idx = np.zeros(size, np.int64)
        self._grid = np.array((*index.origin, 1.0 / index.cell, *index.shape), np.float64)
        self._voxels = np.array((*interior.origin, 1.0 / interior.voxel, *interior.shape),
                                np.float64)  # fmt: skip
        self._voxel_exact = interior.voxel * math.sqrt(3.0) / 2.0
        """Farther than this from the surface the voxel map's inside flag is exact."""
        self._clear = max(self._voxel_exact, params.probe_radius_m - params.recovery_depth_m)
        self.x: tuple[float, float, float] | None = None
        self.was_active = False
        self.failed_solves = 0

    # ------------------------------------------------------------------------------------
    def rows(self, x: tuple[float, float, float], reach: float | None = None) -> ConstraintRows:
        """Constraint rows at x for the triangles within `reach` (default: the look-up
        radius): Li et al.'s local approximation, offset by the probe radius (copies)."""
        rows, _, _ = self._gather(x, self._reach if reach is None else reach, (0.0, 0.0, 0.0))
        return ConstraintRows(rows.a.copy(), rows.b.copy(), rows.rib.copy(),
                              rows.signed_distance, rows.outward, rows.nearest_rib)  # fmt: skip

    def _gather(
        self, x: tuple[float, float, float], reach: float, step: tuple[float, float, float]
    ) -> tuple[ConstraintRows, float, float]:
        """Rows as views of the work buffers (valid until the next call), plus the least
        slack of `step` over them and their largest b: one compiled pass over the grid
        cell's triangles (`position_kernel.gather_rows`)."""
        n, t0, f0, d0, min_slack, max_b, voxel_row = gather_rows(
            x[0], x[1], x[2], self._grid, self._index.starts, self._index.entries,
            self._voxels, self._interior.inside_id, self._index.origin, self._sphere,
            self._affine, self._cp_affine, self._conv7, self._face_rib, reach,
            self.params.probe_radius_m, _PREFILTER_ABOVE, step[0], step[1], step[2],
            self._buf_a, self._buf_b, self._buf_rib,
        )  # fmt: skip
        if t0 < 0 or d0 > reach:
            return self._far_rows(voxel_row), math.inf, -math.inf
        if d0 >= self._clear and voxel_row < 0:
            sd, g, rib0 = d0, (0.0, 0.0, 1.0), 0  # clearly outside: no inside policy needed
        else:
            ox, oy, oz = self._origin
            sd, g = self._signed((x[0] - ox, x[1] - oy, x[2] - oz), d0, t0, f0, voxel_row)
            rib0 = int(self._face_rib[t0])
        if n > self.params.max_rows:  # keep the most constraining rows
            n = keep_most_constraining(self._buf_a, self._buf_b, self._buf_rib, n,
                                       self.params.max_rows)  # fmt: skip
            b = self._buf_b[:n]
            a = self._buf_a[:n]
            max_b = float(b.max())
            min_slack = float((a @ np.array(step) - b).min())
        rows = ConstraintRows(self._buf_a[:n], self._buf_b[:n], self._buf_rib[:n], sd, g, rib0)
        return rows, min_slack, max_b

    def _signed(
        self,
        x4: tuple[float, float, float],
        d0: float,
        tri: int,
        feature: int,
        voxel_row: int,
    ) -> tuple[float, tuple[float, float, float]]:
        """Signed distance and outward direction at the nearest feature. Beyond the voxel
        map's resolution the map answers; closer, the feature's pseudonormal does."""
        m = self._cp_affine[tri * 7 + feature].tolist()
        px, py, pz = x4[0], x4[1], x4[2]
        vx = m[0] * px + m[1] * py + m[2] * pz + m[3]
        vy = m[4] * px + m[5] * py + m[6] * pz + m[7]
        vz = m[8] * px + m[9] * py + m[10] * pz + m[11]
        if d0 > self._voxel_exact:
            out = self._exit(voxel_row)
            sgn = -1.0 if out is not None else 1.0
        else:
            pn = self._topo.pseudonormal(tri if feature == 0 else int(self._feat[tri, feature - 1]))
            sgn = 1.0 if vx * pn[0] + vy * pn[1] + vz * pn[2] >= 0.0 else -1.0
            out = None
        if d0 > 1e-12:
            f = sgn / d0
            return sgn * d0, (vx * f, vy * f, vz * f)
        return 0.0, out or (0.0, 0.0, 1.0)

    def _exit(self, voxel_row: int) -> tuple[float, float, float] | None:
        """The voxel map's way out (None: the voxel is outside every tube)."""
        if voxel_row < 0:
            return None
        d = self._interior.exit_dir[voxel_row].tolist()
        return (d[0], d[1], d[2])

    def _far_rows(self, voxel_row: int) -> ConstraintRows:
        g = self._exit(voxel_row)
        if g is None:
            return ConstraintRows(_EMPTY_A, _EMPTY_B, _EMPTY_I, math.inf, (0.0, 0.0, 1.0), 0)
        return ConstraintRows(_EMPTY_A, _EMPTY_B, _EMPTY_I, -math.inf, g, 0)

    # ------------------------------------------------------------------------------------
    def reset(self, x: tuple[float, float, float]) -> None:
        self.x = (float(x[0]), float(x[1]), float(x[2]))
        self.was_active = False

    def step(self, ref: tuple[float, float, float], dt: float, near_skin: bool) -> PositionStep:
        """Advance the constrained reference one cycle toward `ref`."""
        prm = self.params
        if self.x is None:
            self.reset(ref)
        x = self.x
        assert x is not None
        speed = (
            prm.max_speed_constrained_mps
            if self.was_active
            else (prm.max_speed_near_skin_mps if near_skin else prm.max_speed_free_mps)
        )
        s = speed * dt
        dx, dy, dz = ref[0] - x[0], ref[1] - x[1], ref[2] - x[2]
        nd = math.sqrt(dx * dx + dy * dy + dz * dz)
        if nd > s:
            f = s / nd
            dx, dy, dz = dx * f, dy * f, dz * f
        rows, min_slack, max_b = self._gather(x, prm.probe_radius_m + s + prm.lookup_margin_m,
                                              (dx, dy, dz))  # fmt: skip
        a, b, ribs = rows.a, rows.b, rows.rib
        inside = rows.signed_distance < prm.probe_radius_m - prm.recovery_depth_m
        if inside:  # only motion that reduces the penetration of this tube
            deep = math.isinf(rows.signed_distance)
            g = rows.outward
            m, min_slack, max_b = apply_inside_policy(
                self._buf_a, self._buf_b, self._buf_rib, b.shape[0], rows.nearest_rib,
                g[0], g[1], g[2], prm.escape_cone_deep_rad if deep else prm.escape_cone_rad,
                dx, dy, dz,
            )  # fmt: skip
            a, b, ribs = self._buf_a[:m], self._buf_b[:m], self._buf_rib[:m]
        m = b.shape[0]
        if m == 0:
            return self._accept((x[0] + dx, x[1] + dy, x[2] + dz), False, (), False, 0)
        if min_slack >= -1e-12:  # the wanted step is feasible: no QP
            return self._accept((x[0] + dx, x[1] + dy, x[2] + dz), inside, (), inside, m)
        bound = max(s, max_b)
        bm = b * _MM
        z = self.solver.solve(np.array((dx * _MM, dy * _MM, dz * _MM)), a, bm,
                              bound * _MM * (1.0 + 1e-9))  # fmt: skip
        if z is None:
            return self._fail(inside, m)
        zl = z.tolist()
        zx, zy, zz = zl[0] / _MM, zl[1] / _MM, zl[2] / _MM
        n = math.sqrt(zx * zx + zy * zy + zz * zz)
        if not math.isfinite(n):
            return self._fail(inside, m)
        k = tight_rows(a, bm, m, zl[0], zl[1], zl[2], 1e-6, self._buf_idx)
        limit = self._reach - prm.probe_radius_m
        if n > limit:
            # The probe starts in violation of rows it must clear by more than the look-up
            # sphere covers (a new model, or planes a fast pass brought in): go the QP's way
            # only that far. The shorter step still satisfies every row that holds now
            # (their b ≤ 0) and reduces every violation, so the next cycles finish the move
            # and nothing is ever held for good (never a trap).
            f = limit / n
            zx, zy, zz = zx * f, zy * f, zz * f
        act = tuple(sorted(set(ribs.take(self._buf_idx[:k]).tolist()) - {0}))
        if inside and rows.nearest_rib and rows.nearest_rib not in act:
            act = tuple(sorted((*act, rows.nearest_rib)))
        return self._accept((x[0] + zx, x[1] + zy, x[2] + zz), True, act, inside, m)

    def _accept(
        self,
        x: tuple[float, float, float],
        active: bool,
        ribs: tuple[int, ...],
        inside: bool,
        m: int,
    ) -> PositionStep:
        self.x = x
        self.was_active = active
        return PositionStep(x, active, ribs, inside, m, False)

    def _fail(self, inside: bool, m: int) -> PositionStep:
        self.failed_solves += 1
        self.was_active = True
        assert self.x is not None
        return PositionStep(self.x, True, (), inside, m, True)
