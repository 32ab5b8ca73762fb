"""Random rib tubes and an INDEPENDENT analytic distance to them (no fixture code).

A tube is an elliptical cross-section (semi-major a along the skin normal, semi-minor b
across the rib) swept along a cubic Bézier centre line. The fixture sees only its mesh; the
checks here use the Bézier and the ellipse directly. The mesh is inscribed (vertices on the
ellipses), so the analytic tube bulges out of it by at most the chord sagitta; checks allow
that plus a linearisation tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.anatomy.synthetic.synthetic_anatomy import tube_mesh
from services.vf.params import VFParams
from services.vf.position_fixture import PositionFixture
from services.vf.qp_solver import make_solver
from services.vf.triangle_index import TriangleIndex
from services.vf.tube_interior import TubeInterior
from services.vf.tube_topology import V0, V1, TubeTopology

UP = np.array([0.0, 0.0, 1.0])
_PARAMS = VFParams()


@dataclass
class Tube:
    ctrl: np.ndarray  # (4,3) Bézier control points
    a: float  # semi-major (along the skin normal)
    b: float  # semi-minor
    n_around: int
    samples: int

    def curve(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = np.asarray(s)[:, None]
        p0, p1, p2, p3 = self.ctrl
        c = (1 - s) ** 3 * p0 + 3 * (1 - s) ** 2 * s * p1 + 3 * (1 - s) * s**2 * p2 + s**3 * p3
        d = 3 * (1 - s) ** 2 * (p1 - p0) + 6 * (1 - s) * s * (p2 - p1) + 3 * s**2 * (p3 - p2)
        return c, d / np.linalg.norm(d, axis=1, keepdims=True)

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        c, _ = self.curve(np.linspace(0.0, 1.0, self.samples))
        return tube_mesh(c, UP, self.a, self.b, self.n_around)

    def frames(self, n: int = 3000) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        c, t = self.curve(np.linspace(0.0, 1.0, n))
        nrm = UP - (t @ UP)[:, None] * t
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        return c, t, nrm, np.cross(t, nrm)

    def point(self, s: float, u: float, w: float) -> np.ndarray:
        """Point at curve parameter s, cross-section coordinates (u along N, w along B)."""
        c, t = self.curve(np.array([s]))
        nrm = UP - (t[0] @ UP) * t[0]
        nrm /= np.linalg.norm(nrm)
        return c[0] + u * nrm + w * np.cross(t[0], nrm)

    def sagitta(self) -> float:
        """Largest gap between the analytic ellipse and its inscribed polygon."""
        phi = np.linspace(0, 2 * np.pi, self.n_around + 1)
        mid = 0.5 * (phi[1:] + phi[:-1])
        p = np.stack([self.a * np.cos(phi), self.b * np.sin(phi)], 1)
        m = 0.5 * (p[1:] + p[:-1])
        e = np.stack([self.a * np.cos(mid), self.b * np.sin(mid)], 1)
        return float(np.linalg.norm(e - m, axis=1).max())


_PHI = np.linspace(0.0, 2.0 * np.pi, 4096, endpoint=False)


def ellipse_signed_distance(u: np.ndarray, w: np.ndarray, a: float, b: float) -> np.ndarray:
    """Signed distance (+ outside) from 2D points to the ellipse (u/a)² + (w/b)² = 1."""
    ex, ey = a * np.cos(_PHI), b * np.sin(_PHI)
    d = np.sqrt((u[:, None] - ex[None]) ** 2 + (w[:, None] - ey[None]) ** 2).min(axis=1)
    inside = (u / a) ** 2 + (w / b) ** 2 < 1.0
    return np.where(inside, -d, d)


def tube_signed_distance(tube: Tube, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(signed distance to the analytic tube surface, curve parameter) for points (P,3).

    Uses the cross-section through the nearest centre-line point; valid away from the ends.
    """
    c, t, nrm, bn = tube.frames()
    pts = np.atleast_2d(pts)
    out = np.empty(len(pts))
    par = np.empty(len(pts))
    for lo in range(0, len(pts), 256):
        p = pts[lo : lo + 256]
        i = np.argmin(((p[:, None, :] - c[None]) ** 2).sum(-1), axis=1)
        d = p - c[i]
        d -= np.einsum("ij,ij->i", d, t[i])[:, None] * t[i]
        out[lo : lo + 256] = ellipse_signed_distance(
            np.einsum("ij,ij->i", d, nrm[i]), np.einsum("ij,ij->i", d, bn[i]), tube.a, tube.b
        )
        par[lo : lo + 256] = i / (len(c) - 1)
    return out, par


def random_tube(rng: np.random.Generator, y0: float = 0.0) -> Tube:
    length = rng.uniform(0.10, 0.16)
    dbar = rng.uniform(0.004, 0.007)
    xs = np.array([0.0, 1 / 3, 2 / 3, 1.0]) * length - length / 2
    ys = y0 + rng.uniform(-0.012, 0.012, 4)
    zs = rng.uniform(-0.006, 0.006, 4)
    return Tube(
        ctrl=np.stack([xs, ys, zs], 1),
        a=1.5 * dbar,  # full major λ d̄ = 3 d̄
        b=1.0 * dbar,  # full minor = 2/3 of the major
        n_around=32,
        samples=int(length / 0.002) + 1,
    )


def make_fixture(tubes: list[Tube], solver: str = "daqp") -> PositionFixture:
    topo = TubeTopology.build([t.mesh() for t in tubes], [101 + i for i in range(len(tubes))])
    corners = topo.tri_data[:, V0:V1].reshape(-1, 3, 3)
    index = TriangleIndex.build(corners, _PARAMS.lookup_radius_m, _PARAMS.index_cell_m)
    interior = TubeInterior.build(corners, _PARAMS.interior_voxel_m)
    return PositionFixture(topo, index, interior, _PARAMS, make_solver(solver, _PARAMS.max_rows))
