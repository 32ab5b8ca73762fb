"""Forbidden-region fixture on the rib-tube meshes (unilateral, mesh based).

QP (paper, eq. 1): min ‖Δx − Δx_d‖ s.t. A Δx ≥ b, one half-space per relevant triangle,
built with Li et al. (2020)'s local approximation around x = the previous constrained
reference (the fixture integrates its own state, never the measured TCP):

* look-up sphere: everything the probe sphere (radius r) can touch in one bounded step,
  radius r + v_max·dt_max + margin; triangles come from a grid built once;
* per triangle the closest point CP to x:
  - CP inside the triangle and x on the positive side → face plane       (Condition 1)
  - CP on an edge/vertex that is convex → plane with normal x − CP         (Condition 2)
  - CP on a flat/concave edge or vertex and x on the positive side → face plane (Cond. 3)
  each offset by r (probe sphere), i.e. n·(x + Δx − CP) ≥ r;
* the step is bounded (free / near the skin / while constrained), so a jump of the reference
  (clutch, loss burst) cannot tunnel: every triangle the step can reach is in the QP.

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


_ONES3 = np.ones(3)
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
        self._tri = topology.tri_data
        self._feat = topology.feat_id
        self._conv = topology.feat_convex
        self._reach = params.lookup_radius_m
        self._origin = (float(index.origin[0]), float(index.origin[1]), float(index.origin[2]))
        if tables is None:  # tests build small meshes in place; the follower ships them
            tables = PositionTables.build(topology, index.origin, self._reach)
        self._sphere, self._affine, self._cp_affine = tables.sphere, tables.affine, tables.cp
        self._conv7 = tables.convex7
        self._face_rib = tables.face_rib
        self._ar = np.arange(max(index.max_count, 1))
        self._voxel_exact = interior.voxel * math.sqrt(3.0) / 2.0
        """Farther than this from the surface the voxel map's inside flag is exact."""
        self._clear = max(self._voxel_exact, params.probe_radius_m - params.recovery_depth_m)
        self.x: tuple[float, float, float] | None = None
        self.was_active = False
        self.failed_solves = 0

    # ------------------------------------------------------------------------------------
    def rows(self, x: tuple[float, float, float], reach: float | None = None) -> ConstraintRows:
        """Constraint rows at x for the triangles within `reach` (default: the look-up
        radius): Li et al.'s local approximation, offset by the probe radius.

        Vectorised over the candidate triangles with a fixed, small number of numpy calls
        (each costs about a microsecond whatever the size): one matmul evaluates 16 affine
        functions per triangle, from which the closest feature of each triangle follows
        (face, edge j, vertex j); a second matmul gives x − CP for the kept rows.
        """
        if reach is None:
            reach = self._reach
        ox, oy, oz = self._origin
        px, py, pz = x[0] - ox, x[1] - oy, x[2] - oz
        xx = px * px + py * py + pz * pz
        cand = self._index.query(x[0], x[1], x[2])
        if cand.shape[0] == 0:
            return self._far_rows(x)
        x4 = np.array((px, py, pz, 1.0))
        if cand.shape[0] > _PREFILTER_ABOVE:  # bounding spheres first (dense meshes)
            near = cand[(self._sphere.take(cand, axis=0) @ x4) <= -xx]
        else:
            near = cand
        k = near.shape[0]
        if k == 0:
            return self._far_rows(x)
        lt = (self._affine.take(near, axis=0).reshape(-1, 4) @ x4).reshape(k, 16).T.copy()
        h = lt[3]
        tau = lt[4:7]
        face = np.where(np.minimum(np.minimum(lt[0], lt[1]), lt[2]) >= 0.0, h * h - xx, np.inf)
        edge = np.where(np.abs(tau) < 0.5, lt[13:16] - tau * lt[7:10], np.inf)
        cands = np.concatenate((face[None], edge, lt[10:13]))  # face, edges, vertices
        f = cands.argmin(axis=0)
        d2 = cands[f, self._ar[:k]]  # |x − CP|² − |x|²
        n7 = near * 7
        idx = n7 + f
        conv = self._conv7.take(idx)
        sel = ((d2 <= reach * reach - xx) & (conv | (h >= 0.0))).nonzero()[0]
        i0 = int(d2.argmin())
        d0 = math.sqrt(max(float(d2[i0]) + xx, 0.0))
        if d0 > reach:
            return self._far_rows(x)
        if d0 >= self._clear and self._interior.exit_direction(x[0], x[1], x[2]) is None:
            sd, g, rib0 = d0, (0.0, 0.0, 1.0), 0  # clearly outside: no inside policy needed
        else:
            sd, g = self._signed((px, py, pz), d0, int(near[i0]), int(f[i0]), x)
            rib0 = int(self._face_rib[near[i0]])
        if sel.shape[0] == 0:
            return ConstraintRows(_EMPTY_A, _EMPTY_B, _EMPTY_I, sd, g, rib0)
        # Condition 2 rows use the convex feature, Conditions 1 and 3 the face (feature 0).
        ridx = np.where(conv, idx, n7).take(sel)
        vec = (self._cp_affine.take(ridx, axis=0).reshape(-1, 4) @ x4).reshape(-1, 3)
        dist = np.sqrt((vec * vec) @ _ONES3)
        np.maximum(dist, 1e-12, out=dist)
        a = vec / dist[:, None]
        b = self.params.probe_radius_m - dist
        rib = self._face_rib.take(near.take(sel))
        if b.shape[0] > self.params.max_rows:  # keep the most constraining rows
            keep = np.argpartition(-b, self.params.max_rows - 1)[: self.params.max_rows]
            a, b, rib = a[keep], b[keep], rib[keep]
        return ConstraintRows(a, b, rib, sd, g, rib0)

    def _signed(
        self,
        x4: tuple[float, float, float],
        d0: float,
        tri: int,
        feature: int,
        x: tuple[float, float, float],
    ) -> tuple[float, tuple[float, float, float]]:
        """Signed distance and outward direction at the nearest feature. Beyond the voxel
        map's resolution the map answers; closer, the feature's pseudonormal does."""
        m = self._cp_affine[tri * 7 + feature].tolist()
        px, py, pz = x4[0], x4[1], x4[2]
        vx = m[0] * px + m[1] * py + m[2] * pz + m[3]
        vy = m[4] * px + m[5] * py + m[6] * pz + m[7]
        vz = m[8] * px + m[9] * py + m[10] * pz + m[11]
        if d0 > self._voxel_exact:
            out = self._interior.exit_direction(x[0], x[1], x[2])
            sgn = -1.0 if out is not None else 1.0
        else:
            pn = self._topo.pseudonormal(tri if feature == 0 else int(self._feat[tri, feature - 1]))
            sgn = 1.0 if vx * pn[0] + vy * pn[1] + vz * pn[2] >= 0.0 else -1.0
            out = None
        if d0 > 1e-12:
            f = sgn / d0
            return sgn * d0, (vx * f, vy * f, vz * f)
        return 0.0, out or (0.0, 0.0, 1.0)

    def _far_rows(self, x: tuple[float, float, float]) -> ConstraintRows:
        g = self._interior.exit_direction(x[0], x[1], x[2])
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
        rows = self.rows(x, prm.probe_radius_m + s + prm.lookup_margin_m)
        a, b, ribs = rows.a, rows.b, rows.rib
        inside = rows.signed_distance < prm.probe_radius_m - prm.recovery_depth_m
        if inside:  # only motion that reduces the penetration of this tube
            ok = (b <= 0.0) & (ribs != rows.nearest_rib)
            deep = math.isinf(rows.signed_distance)
            cone = escape_cone(rows.outward, prm.escape_cone_deep_rad if deep
                               else prm.escape_cone_rad)  # fmt: skip
            a = np.concatenate([a[ok], cone])
            b = np.concatenate([b[ok], _ZERO4])
            ribs = np.concatenate([ribs[ok], np.full(4, rows.nearest_rib, np.int32)])
        m = b.shape[0]
        if m == 0:
            return self._accept((x[0] + dx, x[1] + dy, x[2] + dz), False, (), False, 0)
        step = np.array((dx, dy, dz))
        slack = a @ step - b
        if slack[slack.argmin()] >= -1e-12:  # the wanted step is feasible: no QP
            return self._accept((x[0] + dx, x[1] + dy, x[2] + dz), inside, (), inside, m)
        bound = max(s, float(b[b.argmax()]))
        bm = b * _MM
        z = self.solver.solve(step * _MM, a, bm, bound * _MM * (1.0 + 1e-9))
        if z is None:
            return self._fail(inside, m)
        zl = z.tolist()
        zx, zy, zz = zl[0] / _MM, zl[1] / _MM, zl[2] / _MM
        n = math.sqrt(zx * zx + zy * zy + zz * zz)
        if not n <= self._reach - prm.probe_radius_m:  # NaN, or past the look-up sphere
            return self._fail(inside, m)
        rl = ribs.tolist()
        act = tuple(sorted({rl[i] for i, v in enumerate((a @ z - bm).tolist()) if v <= 1e-6}
                           - {0}))  # fmt: skip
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


_ZERO4 = np.zeros(4)


def escape_cone(g: tuple[float, float, float], beta: float) -> np.ndarray:
    """Four rows m·Δx ≥ 0 whose intersection is the pyramid of steps within 90° − beta of
    the outward direction g: every allowed step reduces the penetration to first order by
    at least sin(beta)·|Δx|, enough to beat the second-order deepening of sliding along the
    inside of a convex tube; Δx = 0 stays allowed, so nothing moves unless the operator
    does."""
    gx, gy, gz = g
    if abs(gx) < 0.9:
        tx, ty, tz = 0.0, gz, -gy  # g × e_x
    else:
        tx, ty, tz = -gz, 0.0, gx  # g × e_y
    n = math.sqrt(tx * tx + ty * ty + tz * tz)
    tx, ty, tz = tx / n, ty / n, tz / n
    ux, uy, uz = gy * tz - gz * ty, gz * tx - gx * tz, gx * ty - gy * tx
    c, s = math.cos(beta), math.sin(beta)
    return np.array(
        [
            (c * gx - s * tx, c * gy - s * ty, c * gz - s * tz),
            (c * gx + s * tx, c * gy + s * ty, c * gz + s * tz),
            (c * gx - s * ux, c * gy - s * uy, c * gz - s * uz),
            (c * gx + s * ux, c * gy + s * uy, c * gz + s * uz),
        ]
    )
