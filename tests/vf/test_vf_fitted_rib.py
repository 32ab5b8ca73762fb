"""A rib tube of the fitted default patient, where a Condition-3 face plane is wrong.

The fitted tubes twist with the skin normal, which gives their mesh saddle vertices and
barely concave edges. There a face's plane cuts into free space: with the probe touching
the tube legitimately (2 mm from it), the face plane of a neighbour lay 1.5 mm away, the
QP demanded a 0.5 mm jump the look-up sphere does not cover, every solve "failed", and the
fixture held the probe for good (a trap). The data: the right rib-3 tube mesh and a loop of
operator references pressing across it and back (`services.bench.vf.skin_trajectory`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from services.vf.params import VFParams
from services.vf.position_fixture import PositionFixture
from services.vf.qp_solver import SOLVERS, make_solver
from services.vf.triangle_index import TriangleIndex
from services.vf.tube_interior import TubeInterior
from services.vf.tube_topology import V0, V1, TubeTopology

DATA = Path(__file__).parent / "data" / "fitted_right_rib3.npz"
PARAMS = VFParams()


def _closest_distance(p: np.ndarray, tri: np.ndarray) -> float:
    """Distance from point p to the triangles (T,3,3) whose centroid is within 1 cm, by
    brute force on a barycentric grid (independent of the fixture's closed-form features)."""
    tri = tri[np.linalg.norm(tri.mean(axis=1) - p, axis=1) < 0.01]
    if len(tri) == 0:
        return np.inf
    u = np.linspace(0.0, 1.0, 41)
    uu, vv = np.meshgrid(u, u)
    keep = uu + vv <= 1.0
    w = np.stack([1.0 - uu[keep] - vv[keep], uu[keep], vv[keep]], 1)  # (S,3)
    pts = np.einsum("sk,tkj->tsj", w, tri)
    return float(np.sqrt(((pts - p) ** 2).sum(-1)).min())


def _fixture(solver: str) -> tuple[PositionFixture, np.ndarray, np.ndarray]:
    data = np.load(DATA)
    topo = TubeTopology.build([(data["vertices"], data["faces"])], [103])
    corners = topo.tri_data[:, V0:V1].reshape(-1, 3, 3)
    index = TriangleIndex.build(corners, PARAMS.lookup_radius_m, PARAMS.index_cell_m)
    interior = TubeInterior.build(corners, PARAMS.interior_voxel_m)
    fx = PositionFixture(topo, index, interior, PARAMS, make_solver(solver, PARAMS.max_rows))
    return fx, corners, data["refs"]


def test_the_fixture_slides_over_a_twisted_fitted_tube_without_a_trap_or_penetration():
    for solver in SOLVERS:
        fx, corners, refs = _fixture(solver)
        fx.reset(tuple(refs[0]))
        active = 0
        worst = np.inf
        for i, ref in enumerate(refs):
            r = fx.step(tuple(ref), PARAMS.nominal_dt_s, True)
            assert not r.failed, f"{solver}: solve failed at step {i}"
            active += r.active
            if i % 10 == 0:
                worst = min(worst, _closest_distance(np.array(r.position), corners))
                rows = fx.rows(r.position)
                # touching the tube from outside, no row may claim the probe is 0.5 mm in
                assert rows.b.size == 0 or rows.b.max() < 1e-5, (solver, i, rows.b.max())
        assert active > 1000  # it did press against the tube, most of the loop
        # never nearer the mesh than the probe radius, less a linearisation slack
        assert worst >= PARAMS.probe_radius_m - 1e-5, (solver, worst)


class _Overshooting:
    """A solver whose answer is feasible but longer than the look-up sphere allows."""

    name = "overshooting"

    def solve(self, target, a, b, bound):
        return np.array([0.0, 0.0, 5.0])  # mm, straight up (away from the tube below)


def test_a_step_past_the_lookup_sphere_is_shortened_not_held():
    fx, _, refs = _fixture("active-set")
    fx.solver = _Overshooting()
    start = np.array(refs[0])
    fx.reset(tuple(start))
    limit = PARAMS.lookup_radius_m - PARAMS.probe_radius_m
    shortened = 0
    for ref in refs[:1500]:
        before = np.array(fx.x)
        r = fx.step(tuple(ref), PARAMS.nominal_dt_s, True)
        assert not r.failed
        moved = np.linalg.norm(np.array(r.position) - before)
        assert moved <= limit + 1e-12
        shortened += r.active and moved > 0.999 * limit
    assert shortened > 10 and fx.failed_solves == 0
