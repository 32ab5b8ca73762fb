"""Position fixture: never penetrates, never tunnels, leads out, rejoins, slides."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from vf_tube_cases import Tube, make_fixture, random_tube, tube_signed_distance

from services.vf.params import VFParams
from services.vf.position_fixture import PositionFixture

PARAMS = VFParams()
R = PARAMS.probe_radius_m
LIN_TOL = 2e-6
"""Linearisation slack of one cycle (s²/2r at most ~6 µm free; observed far below)."""

SETTINGS = settings(
    max_examples=10,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
    phases=(Phase.explicit, Phase.generate),  # report the failing example; no slow shrink
)


def run(fx: PositionFixture, refs: np.ndarray, dt: float = 0.001) -> np.ndarray:
    out = np.empty_like(refs)
    for i, r in enumerate(refs):
        out[i] = fx.step((float(r[0]), float(r[1]), float(r[2])), dt, False).position
    return out


def penetration(tubes: list[Tube], pts: np.ndarray) -> float:
    """Worst analytic penetration of the probe sphere, minus the mesh's inscribed gap."""
    worst = -math.inf
    for t in tubes:
        sd, par = tube_signed_distance(t, pts)
        ok = (par > 0.05) & (par < 0.95)  # away from the caps
        if ok.any():
            worst = max(worst, float((R - sd[ok]).max()) - t.sagitta())
    return worst


def segment(p0: np.ndarray, p1: np.ndarray, speed: float, hold: int) -> np.ndarray:
    n = max(int(np.linalg.norm(p1 - p0) / (speed * 1e-3)), 1)
    s = np.minimum(np.arange(1, n + hold + 1) / n, 1.0)[:, None]
    return p0 + s * (p1 - p0)


tube_seed = st.integers(0, 2**31 - 1)


@SETTINGS
@given(
    seed=tube_seed,
    kind=st.sampled_from(["head_on", "grazing", "oblique"]),
    speed=st.sampled_from([0.01, 0.05, 0.3, 2.0]),
    phi=st.floats(-1.2, 1.2),
    s=st.floats(0.3, 0.7),
)
def test_probe_never_penetrates_a_tube(seed: int, kind: str, speed: float, phi: float, s: float):
    rng = np.random.default_rng(seed)
    tube = random_tube(rng)
    fx = make_fixture([tube])
    # start outside, in the cross-section plane at angle phi from the skin normal
    far = 1.6 * tube.a + R + 0.01
    start = tube.point(s, far * math.cos(phi), far * math.sin(phi))
    if kind == "head_on":  # straight through the centre line and out the other side
        end = tube.point(s, -far * math.cos(phi), -far * math.sin(phi))
    elif kind == "grazing":  # mostly along the tube, drifting into its surface
        u, w = math.cos(phi), math.sin(phi)
        start = tube.point(s - 0.15, (tube.a + R + 0.002) * u, (tube.b + R + 0.002) * w)
        end = tube.point(s + 0.15, (tube.a - 0.5 * R) * u, (tube.b - 0.5 * R) * w)
    else:  # into the tube at 45° to its axis
        end = tube.point(min(s + 0.1, 0.9), 0.0, 0.0)
    fx.reset(tuple(start))
    refs = segment(start, end, speed, 50)[:700]
    pos = run(fx, refs)
    assert penetration([tube], pos) <= LIN_TOL
    assert fx.failed_solves == 0


@SETTINGS
@given(seed=tube_seed, s=st.floats(0.3, 0.7), phi=st.floats(-0.5, 0.5))
def test_reference_jumping_across_a_rib_does_not_tunnel(seed: int, s: float, phi: float):
    rng = np.random.default_rng(seed)
    tube = random_tube(rng)
    fx = make_fixture([tube])
    near = tube.point(s, 0.3 * tube.a, tube.b + R + 0.001)  # beside the rib, one side
    far = tube.point(s, 0.3 * tube.a, -(tube.b + R + 0.004))  # the other side
    fx.reset(tuple(near))
    refs = np.repeat(far[None], 400, axis=0)  # one-cycle jump, then held there
    pos = run(fx, refs)
    assert penetration([tube], pos) <= LIN_TOL
    _, _, nrm, _ = tube.frames()
    side0 = (near - tube.point(s, 0, 0)) @ np.cross(tube.curve(np.array([s]))[1][0], nrm[0])
    c = np.array([tube.point(s, 0.0, 0.0)])
    sides = (pos - c) @ np.cross(tube.curve(np.array([s]))[1][0], nrm[0])
    assert np.all(np.sign(sides) == np.sign(side0)), "crossed to the other side of the rib"


@SETTINGS
@given(
    seed=tube_seed,
    s=st.floats(0.3, 0.7),
    depth=st.floats(0.0, 0.95),
    phi=st.floats(0.0, 2 * math.pi),
)
def test_starting_inside_a_tube_leads_out_and_never_deepens(
    seed: int, s: float, depth: float, phi: float
):
    rng = np.random.default_rng(seed)
    tube = random_tube(rng)
    fx = make_fixture([tube])
    k = 1 - depth
    inside = tube.point(s, k * tube.a * math.cos(phi), k * tube.b * math.sin(phi))
    # the operator pulls out through the side the probe is nearest to (radially outward)
    target = tube.point(
        s, (tube.a + R + 0.01) * math.cos(phi), (tube.b + R + 0.01) * math.sin(phi)
    )
    fx.reset(tuple(inside))
    pos = run(fx, np.repeat(target[None], 1500, axis=0))
    sd, _ = tube_signed_distance(tube, pos)
    pen = R - sd
    # never deeper than at the start (beyond the mesh/linearisation slack)
    assert np.all(pen <= pen[0] + tube.sagitta() + 1e-5)
    assert np.linalg.norm(pos[-1] - target) < 1e-9, "did not get out to the reference"


@SETTINGS
@given(seed=tube_seed, s=st.floats(0.3, 0.7), speed=st.sampled_from([0.02, 0.2, 1.0]))
def test_constrained_rejoins_the_reference_once_it_leaves(seed: int, s: float, speed: float):
    rng = np.random.default_rng(seed)
    tube = random_tube(rng)
    fx = make_fixture([tube])
    above = tube.point(s, tube.a + R + 0.008, 0.0)
    inside = tube.point(s, 0.0, 0.0)
    beside = tube.point(s, 0.0, tube.b + R + 0.01)
    refs = np.concatenate(
        [segment(above, inside, speed, 100), segment(inside, beside, speed, 1500)]
    )
    fx.reset(tuple(above))
    pos = run(fx, refs)
    assert penetration([tube], pos) <= LIN_TOL
    assert np.linalg.norm(pos[-1] - beside) < 1e-9
    assert not fx.was_active


@SETTINGS
@given(seed=tube_seed, s=st.floats(0.35, 0.55), alpha=st.floats(math.radians(10), math.radians(45)))
def test_slides_tangentially_along_the_tube(seed: int, s: float, alpha: float):
    """Reference driven into the rib at `alpha` from its normal: ≥ 50 % of the commanded
    motion along the rib survives (it slides, it does not stick)."""
    rng = np.random.default_rng(seed)
    tube = random_tube(rng)
    fx = make_fixture([tube])
    c, t = tube.curve(np.array([s]))
    start = tube.point(s, tube.a + R + 0.0005, 0.0)
    nn = start - c[0]
    nn /= np.linalg.norm(nn)
    direction = -math.cos(alpha) * nn + math.sin(alpha) * t[0]
    end = start + 0.012 * direction
    refs = segment(start, end, 0.02, 300)
    fx.reset(tuple(start))
    pos = run(fx, refs)
    commanded = (end - start) @ t[0]
    progress = (pos[-1] - start) @ t[0]
    assert progress >= 0.5 * commanded
    assert penetration([tube], pos) <= LIN_TOL


def test_two_neighbouring_ribs_funnel_into_the_gap():
    rng = np.random.default_rng(7)
    tubes = [random_tube(rng, y0=0.0), random_tube(rng, y0=0.028)]
    fx = make_fixture(tubes)
    start = tubes[0].point(0.5, tubes[0].a + R + 0.01, 0.0)
    end = start + np.array([0.0, 0.014, -0.02])
    fx.reset(tuple(start))
    pos = run(fx, segment(start, end, 0.05, 800))
    assert penetration(tubes, pos) <= LIN_TOL


@pytest.mark.parametrize("solver", ["osqp", "quadprog"])
def test_other_solvers_give_the_same_trajectory(solver: str):
    rng = np.random.default_rng(3)
    tube = random_tube(rng)
    start = tube.point(0.4, tube.a + R + 0.004, 0.001)
    end = tube.point(0.6, -0.5 * tube.a, 0.0)
    refs = segment(start, end, 0.1, 200)
    ref_fx = make_fixture([tube])
    ref_fx.reset(tuple(start))
    other = make_fixture([tube], solver)
    other.reset(tuple(start))
    a = run(ref_fx, refs)
    b = run(other, refs)
    assert np.abs(a - b).max() < 1e-6
