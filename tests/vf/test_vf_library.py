"""Solver agreement with a brute-force QP, spatial index completeness, inside map, cues,
facade behaviour (enable switch, reset, model swap), shipping the geometry."""

from __future__ import annotations

import io
import itertools
import math
import pickle

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from vf_tube_cases import make_fixture, random_tube, tube_signed_distance

import schemas
from services.anatomy.synthetic.synthetic_anatomy import synthetic_model
from services.vf.cues import CueParameters, CueSynthesiser
from services.vf.fixture_geometry import FixtureGeometry
from services.vf.params import VFParams
from services.vf.qp_solver import SOLVERS, make_solver
from services.vf.triangle_index import TriangleIndex
from services.vf.tube_interior import TubeInterior
from services.vf.tube_topology import V0, V1, TubeTopology
from services.vf.virtual_fixtures import VirtualFixtures

SETTINGS = settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
    phases=(Phase.explicit, Phase.generate),
)
PARAMS = VFParams()


@pytest.fixture(scope="module")
def model() -> schemas.AnatomyModel:
    return synthetic_model()


@pytest.fixture(scope="module")
def geometry(model) -> FixtureGeometry:
    return FixtureGeometry.build(model, PARAMS)


def brute_force_qp(target: np.ndarray, a: np.ndarray, b: np.ndarray, bound: float):
    """Enumerate active sets (≤ 3 of the rows and box faces): min ‖z − target‖."""
    rows = list(a) + [e for i in range(3) for e in (np.eye(3)[i], -np.eye(3)[i])]
    rhs = list(b) + [-bound] * 6
    am, bm = np.array(rows), np.array(rhs)
    best, best_val = None, math.inf
    for k in range(4):
        for act in itertools.combinations(range(len(rows)), k):
            z = target.copy()
            if k:
                g = am[list(act)]
                gg = g @ g.T
                if np.linalg.cond(gg) > 1e10:
                    continue  # (near-)dependent rows: another active set covers it
                lam = np.linalg.solve(gg, bm[list(act)] - g @ target)
                z = target + g.T @ lam
            if np.all(am @ z >= bm - 1e-10):
                v = float(np.sum((z - target) ** 2))
                if v < best_val - 1e-15:
                    best, best_val = z, v
    return best


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1), s=st.floats(0.2, 0.8), phi=st.floats(0, 2 * math.pi),
       gap=st.floats(-0.0001, 0.0004), d=st.tuples(*[st.floats(-1, 1)] * 3))  # fmt: skip
def test_qp_matches_brute_force_and_every_solver(seed, s, phi, gap, d):
    """Rows taken from the fixture near a random tube; target = a bounded step."""
    rng = np.random.default_rng(seed)
    tube = random_tube(rng)
    fx = make_fixture([tube])
    dist = PARAMS.probe_radius_m + gap
    x = tube.point(s, (tube.a + dist) * math.cos(phi), (tube.b + dist) * math.sin(phi))
    rows = fx.rows(tuple(x))
    if rows.b.size == 0:
        return
    step = np.array(d) * 0.16  # mm
    bound = max(0.16, float(rows.b.max()) * 1000)
    ref = brute_force_qp(step, rows.a, rows.b * 1000, bound)
    for name in SOLVERS:
        z = make_solver(name).solve(step, rows.a, rows.b * 1000, bound)
        if ref is None:
            assert z is None
        else:
            assert z is not None
            assert np.abs(z - ref).max() / 1000 < 1e-6  # metres


@settings(SETTINGS, max_examples=60)
@given(seed=st.integers(0, 2**31 - 1), m=st.integers(1, 12), feasible=st.booleans())
def test_active_set_solver_matches_brute_force_on_random_qps(seed, m, feasible):
    """Random polytopes (often infeasible ones too), not only fixture rows: the compiled
    dual active-set method against the exhaustive active-set enumeration."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(m, 3))
    a /= np.linalg.norm(a, axis=1)[:, None]
    inner = rng.normal(size=3) * 0.5
    b = a @ inner - (rng.uniform(0.0, 1.0, m) if feasible else -rng.uniform(0.0, 1.0, m))
    target = rng.normal(size=3) * 2.0
    ref = brute_force_qp(target, a, b, 3.0)
    z = make_solver("active-set").solve(target, a, b, 3.0)
    if ref is None:
        assert z is None
    else:
        assert z is not None and np.abs(z - ref).max() < 1e-7


def test_infeasible_qp_holds_and_counts():
    a = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    b = np.array([0.1, 0.1])  # z ≥ 0.1 and z ≤ −0.1
    for name in SOLVERS:
        assert make_solver(name).solve(np.zeros(3), a, b, 1.0) is None


@settings(SETTINGS, max_examples=8)
@given(seed=st.integers(0, 2**31 - 1), pts=st.integers(0, 2**31 - 1))
def test_index_lists_every_triangle_within_the_lookup_radius(seed, pts):
    rng = np.random.default_rng(seed)
    tube = random_tube(rng)
    v, f = tube.mesh()
    corners = v[f]
    idx = TriangleIndex.build(corners, PARAMS.lookup_radius_m, PARAMS.index_cell_m)
    prng = np.random.default_rng(pts)
    cen = corners.mean(axis=1)
    w = prng.dirichlet([1, 1, 1], size=100)
    w = np.concatenate([w, np.eye(3)])
    for p in cen[prng.integers(0, len(cen), 10)] + prng.normal(size=(10, 3)) * 0.003:
        listed = set(idx.query(*p).tolist())
        # brute force over the triangles near p: dense barycentric samples + the corners
        close = np.nonzero(np.linalg.norm(cen - p, axis=1) < PARAMS.lookup_radius_m + 0.006)[0]
        samples = np.einsum("sk,tkj->tsj", w, corners[close])
        dmin = np.sqrt(((samples - p) ** 2).sum(-1)).min(axis=1)
        near = set(close[dmin <= PARAMS.lookup_radius_m].tolist())
        assert near <= listed


def test_index_cost_does_not_grow_with_mesh_size():
    rng = np.random.default_rng(1)
    tube = random_tube(rng)
    counts = []
    for n_around, samples in ((16, 40), (64, 200)):
        tube.n_around, tube.samples = n_around, samples
        v, f = tube.mesh()
        idx = TriangleIndex.build(v[f], PARAMS.lookup_radius_m, PARAMS.index_cell_m)
        counts.append((len(f), idx.max_count))
    # 20× the triangles, candidates per cell grow with local density only, never with the
    # number of triangles elsewhere: compare with a global scan
    assert counts[1][1] < counts[1][0] / 50


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1))
def test_inside_map_agrees_with_the_analytic_tube_away_from_its_surface(seed):
    rng = np.random.default_rng(seed)
    tube = random_tube(rng)
    v, f = tube.mesh()
    interior = TubeInterior.build(v[f], PARAMS.interior_voxel_m)
    prng = np.random.default_rng(seed + 1)
    pts = np.array([
        tube.point(prng.uniform(0.2, 0.8), prng.uniform(-1.6, 1.6) * tube.a,
                   prng.uniform(-1.6, 1.6) * tube.b)
        for _ in range(150)
    ])  # fmt: skip
    sd, _ = tube_signed_distance(tube, pts)
    far = np.abs(sd) > PARAMS.interior_voxel_m * math.sqrt(3) / 2 + tube.sagitta()
    flags = np.array([interior.exit_direction(*p) is not None for p in pts])
    assert np.array_equal(flags[far], (sd < 0)[far])


def _Status(position_active, orientation_active, error=(0.0, 0.0, 0.0), **cue):
    """A VFStatus as the follower sends it, with these activations and cue parameters."""
    return schemas.VFStatus(
        epoch=1, seq=1, send_time_ns=1, enabled=True, position_active=position_active,
        orientation_active=orientation_active, orientation_error=error,
        **CueParameters.of(VFParams(**{f"cue_{k}": v for k, v in cue.items()})).status_fields(),
    )  # fmt: skip


def test_vibrotactile_wave_and_orientation_cue():
    up = lambda: (0.0, 0.0, 1.0)  # noqa: E731
    cues = CueSynthesiser(ramp_s=0.0)
    assert cues.step(1e-3, _Status(False, False), up, 1.0) == (0.0,) * 6
    cues = CueSynthesiser(ramp_s=0.0)
    wave = np.array([cues.step(1e-4, _Status(True, False), up, 1.0)[2] for _ in range(500)])
    t = np.arange(1, 501) * 1e-4
    assert abs(wave.max() - 0.45) < 1e-3 and abs(wave.min() + 0.45) < 1e-3
    assert np.allclose(wave, 0.45 * np.sin(2 * np.pi * 80 * t))
    status = _Status(True, True, (0.1, -0.2, 0.05), amplitude_n=0.9, torque_gain=0.5)
    cues = CueSynthesiser(ramp_s=0.0)
    wrench = cues.step(1 / 320, status, up, 1.0)  # a quarter period: sin = 1
    assert np.allclose(wrench, (0, 0, 0.9, 0.05, -0.1, 0.025))
    assert cues.step(1e-3, status, up, 0.0) == (0.0,) * 6  # nothing fresh: no cue


def test_the_cue_fades_in_over_its_ramp_and_follows_the_probe_axis():
    axis = (0.6, 0.0, 0.8)
    cues = CueSynthesiser(ramp_s=0.005)
    peaks = []
    for _ in range(40):
        f = cues.step(1e-3 / 8, _Status(True, False), lambda: axis, 1.0)[:3]
        peaks.append(np.linalg.norm(f))
        assert np.allclose(np.cross(f, axis), 0.0, atol=1e-12)  # along the probe axis
    assert max(peaks[:8]) < 0.45 * 8 / 40 + 1e-9  # the envelope is still low
    assert cues.envelope == 1.0


def _down(angle: float = 0.0) -> tuple[float, float, float, float]:
    """Probe z pointing down (into the chest), rotated `angle` about world x."""
    a = (math.pi + angle) / 2
    return (math.cos(a), math.sin(a), 0.0, 0.0)


def test_facade_constrains_reports_and_cues(geometry, model):
    vf = VirtualFixtures(geometry, PARAMS)
    cl = model.tubes[2].centre_line.astype(float)
    start = cl[60] + np.array([0.0, 0.0, 0.02])
    vf.reset(tuple(start), _down())
    res = None
    for i in range(600):
        target = cl[60] + np.array([0.0, 0.0, -0.005])  # push through the rib
        res = vf.step(tuple(target), _down(0.8), i * 1e-3)  # tilted 0.8 rad: outside cones
    assert res is not None
    assert res.position_active and res.active_ribs == (model.tubes[2].rib_id,)
    assert res.orientation_active and res.active_cones
    assert res.cue == CueParameters.of(PARAMS)
    assert np.linalg.norm(res.orientation_error) > 0.3  # pulls back toward the cones
    st_ = schemas.VFStatus(epoch=1, seq=1, send_time_ns=1, **res.status_fields())
    assert st_.active_ribs == [model.tubes[2].rib_id]
    assert (st_.cue_amplitude_n, st_.cue_frequency_hz, st_.cue_torque_gain) == (
        PARAMS.cue_amplitude_n, PARAMS.cue_frequency_hz, PARAMS.cue_torque_gain
    )
    assert res.failed_solves == 0


def test_enable_switch_is_a_pass_through_and_switching_on_is_seamless(geometry, model):
    vf = VirtualFixtures(geometry, PARAMS)
    cl = model.tubes[2].centre_line.astype(float)
    inside = tuple(cl[60])
    vf.enabled = False
    r = vf.step(inside, _down(1.0), 0.0)
    assert r.position == inside and not r.enabled and not r.position_active
    vf.enabled = True  # switched on over a rib: the inside policy, no jump
    r = vf.step(inside, _down(1.0), 0.001)
    assert np.linalg.norm(np.subtract(r.position, inside)) < 1e-3
    assert r.inside_tube


def test_swap_geometry_between_cycles_keeps_the_pose(geometry, model):
    vf = VirtualFixtures(geometry, PARAMS)
    p = tuple(model.tubes[2].centre_line[60].astype(float) + np.array([0, 0.0125, 0.01]))
    vf.reset(p, _down())
    for i in range(5):
        vf.step(p, _down(), i * 1e-3)
    other = FixtureGeometry.from_arrays({k: a.copy() for k, a in geometry.arrays().items()})
    vf.swap_geometry(other)
    r = vf.step(p, _down(), 5e-3)
    assert r.position == pytest.approx(p)
    assert vf.geometry is other


def test_geometry_ships_as_arrays_and_by_pickle_bit_exact(geometry, model):
    buf = io.BytesIO()  # the arrays are plain: any container takes them (an npz, in memory)
    np.savez(buf, **geometry.arrays())
    buf.seek(0)
    with np.load(buf) as shipped:
        back = FixtureGeometry.from_arrays(shipped)
    again = pickle.loads(pickle.dumps(geometry))
    for g in (back, again):
        assert np.array_equal(g.topology.tri_data, geometry.topology.tri_data)
        assert np.array_equal(g.index.entries, geometry.index.entries)
        assert g.index.shape == geometry.index.shape
        assert g.skin.k == geometry.skin.k
    off = np.array([0, 0.003, 0.006])
    cl = model.tubes[3].centre_line.astype(float)
    traj = [(tuple(cl[50 + i // 10] + off), _down(0.3), i * 1e-3) for i in range(200)]
    outs = []
    for g in (geometry, back, again):
        vf = VirtualFixtures(g, PARAMS)
        vf.reset(traj[0][0], traj[0][1])
        outs.append([vf.step(*t).position for t in traj])
    assert outs[0] == outs[1] == outs[2]


def test_topology_of_a_closed_tube(model):
    t = model.tubes[0]
    topo = TubeTopology.build([(t.vertices, t.faces)], [t.rib_id])
    assert topo.boundary_edges == 0
    assert topo.vertex_convex.all()  # an elliptical tube on a gently curved line is convex
    n = topo.tri_data[:, 27:30]
    c = topo.tri_data[:, V0:V1].reshape(-1, 3, 3).mean(axis=1)
    cl = t.centre_line.astype(float)
    nearest = cl[np.argmin(((c[:, None] - cl[None]) ** 2).sum(-1), axis=1)]
    side = np.einsum("ij,ij->i", n, c - nearest)
    assert (side > 0).mean() > 0.95  # outward (caps excepted)


def test_loss_burst_and_clutch_jump_cannot_tunnel_through_a_rib(geometry, model):
    """The reference jumps across rib 3 while the clock jumps 50 ms (a loss burst, a clutch
    re-engage): the honoured step is bounded by max_dt, the probe stays on its side."""
    vf = VirtualFixtures(geometry, PARAMS)
    cl = model.tubes[2].centre_line.astype(float)
    c = cl[60]
    start = c + np.array([0.0, 0.0125, 0.0])  # intercostal space above rib 3 (y up)
    vf.reset(tuple(start), _down())
    t = 0.0
    for i in range(300):
        t += 0.05 if i % 10 == 0 else 0.001
        r = vf.step(tuple(c - np.array([0.0, 0.0125, 0.0])), _down(), t)
        assert r.position[1] - c[1] > 0.0, "crossed the rib"
    assert r.position_active and r.active_ribs == (model.tubes[2].rib_id,)


class _FailingSolver:
    name = "failing"

    def solve(self, target, a, b, bound):
        return None


def test_failed_solve_holds_the_last_constrained_pose_and_is_counted(geometry, model):
    vf = VirtualFixtures(geometry, PARAMS, solver=_FailingSolver())
    c = model.tubes[2].centre_line[60].astype(float)
    start = c + np.array([0.0, 0.0125, 0.0])
    vf.reset(tuple(start), _down())
    prev, fails = start, 0
    for i in range(400):
        r = vf.step(tuple(c), _down(), i * 1e-3)  # into the rib
        if vf.position_failed_solves > fails:  # this cycle's position QP failed: pose held
            fails = vf.position_failed_solves
            assert r.position == tuple(prev)
        prev = r.position
        # a feasible wanted step still moves, so the probe never gets into the rib
        assert r.position[1] - c[1] > model.tubes[2].minor_axis_m / 2
    assert fails > 0 and r.failed_solves >= fails


def test_follower_cli_offers_every_solver_default_first() -> None:
    from services.cli.follower import VF_SOLVERS
    from services.vf.qp_solver import DEFAULT_SOLVER, SOLVERS

    assert set(VF_SOLVERS) == set(SOLVERS) and VF_SOLVERS[0] == DEFAULT_SOLVER
