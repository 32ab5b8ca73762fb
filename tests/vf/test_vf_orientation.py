"""Orientation fixture: sign conventions, cone invariance, entry without overshoot, moving
ideal frame, ideal frame construction."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from services.anatomy.synthetic.synthetic_anatomy import synthetic_model
from services.geometry import so3
from services.vf.ideal_frame import IdealFrame
from services.vf.orientation_fixture import OrientationFixture, cone_rows, cone_values
from services.vf.qp_solver import make_solver
from services.vf.skin_neighbourhood import SkinNeighbourhood

SETTINGS = settings(
    max_examples=15,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
    phases=(Phase.explicit, Phase.generate),
)
COS = (math.cos(0.4),) * 3
DT = 0.001
vec3 = st.tuples(*[st.floats(-1.0, 1.0)] * 3)


def fixture(solver: str = "daqp") -> OrientationFixture:
    return OrientationFixture(make_solver(solver, 8), (0.4, 0.4, 0.4), 10.0, 2.0)


def rot(v) -> tuple:
    return so3.matrix_exp(tuple(float(c) for c in v))


def angle_between(a, b) -> float:
    """The rotation angle of aᵀ b."""
    return math.hypot(*so3.matrix_log(so3.matrix_transpose_times(a, b)))


def cone_angles(r, rc) -> np.ndarray:
    h = np.array(cone_values(r, rc, (1.0, 1.0, 1.0))) + 1.0  # cosines
    return np.arccos(np.clip(h, -1, 1))


@SETTINGS
@given(r=vec3, rc=vec3, v=vec3)
def test_cone_row_is_the_derivative_of_the_cone_function(r, rc, v):
    """a_i·v = d/dε h_i(R_old exp(ε v)) at 0, i.e. the paper's −e_iᶜᵀ R_old [e_i]× u."""
    r_old = rot(np.array(r) * 2)
    r_c = rot(np.array(rc) * 2)
    a, h = cone_rows(r_old, r_c, COS)
    eps = 1e-6
    hp = cone_values(so3.matrix_compose(r_old, rot(eps * np.array(v))), r_c, COS)
    hm = cone_values(so3.matrix_compose(r_old, rot(-eps * np.array(v))), r_c, COS)
    for i in range(3):
        num = (hp[i] - hm[i]) / (2 * eps)
        assert abs(num - np.dot(a[i], v)) < 1e-6
        # and the paper's form, built from matrices
        ro = np.array(r_old).reshape(3, 3)
        ec = np.array(r_c).reshape(3, 3)[:, i]
        ei = np.eye(3)[i]
        skew = np.array([[0, -ei[2], ei[1]], [ei[2], 0, -ei[0]], [-ei[1], ei[0], 0]])
        assert np.allclose(-ec @ ro @ skew, a[i], atol=1e-12)
        assert abs(h[i] - (ei @ ro.T @ ec - COS[i])) < 1e-12


@SETTINGS
@given(start=vec3, seed=st.integers(0, 2**31 - 1), big=st.booleans())
def test_stays_inside_every_cone_once_inside(start, seed, big):
    rng = np.random.default_rng(seed)
    rc = rot(rng.normal(size=3))
    r = so3.matrix_compose(rc, rot(np.array(start) * 0.2))  # inside all cones (|angle| ≤ 0.35)
    fx = fixture()
    worst = math.inf
    ref = r
    for k in range(600):
        if k % 50 == 0:  # operator jumps to random, often infeasible, orientations
            ref = so3.matrix_compose(rc, rot(rng.normal(size=3) * (2.0 if big else 0.5)))
        r = fx.step(r, ref, rc, DT).orientation
        worst = min(worst, min(cone_values(r, rc, COS)))
    assert worst >= -2e-6
    assert fx.failed_solves == 0


@settings(SETTINGS, max_examples=6)
@given(axis=vec3, angle=st.floats(0.5, 1.4), seed=st.integers(0, 2**31 - 1))
def test_enters_the_cones_from_outside_without_overshoot(axis, angle, seed):
    rng = np.random.default_rng(seed)
    rc = rot(rng.normal(size=3))
    ax = np.array(axis) + 1e-3
    ax /= np.linalg.norm(ax)
    start = so3.matrix_compose(rc, rot(ax * angle))
    fx = fixture()
    # 1) operator holds the infeasible start: each violated cone value rises monotonically to
    #    its boundary and stops there (no overshoot into the interior)
    r = start
    prev = np.array(cone_values(r, rc, COS))
    for _ in range(2000):
        r = fx.step(r, start, rc, DT).orientation
        h = np.array(cone_values(r, rc, COS))
        bad = prev < 0
        assert np.all(h[bad] >= prev[bad] - 1e-9)
        prev = h
    assert prev.min() >= -5e-3
    # it stops on the boundary of the feasible set (an originally violated cone is tight;
    # two coupled cones may leave one slightly inside), not deep inside it
    assert prev[np.array(cone_values(start, rc, COS)) < 0].min() <= 1e-3
    # 2) operator goes to the ideal frame: the distance to it never grows, it arrives
    r = start
    d_prev = angle_between(r, rc)
    for _ in range(int(angle / 0.002) + 50):
        r = fx.step(r, rc, rc, DT).orientation
        d = angle_between(r, rc)
        assert d <= d_prev + 1e-9
        d_prev = d
    assert d_prev < 1e-6


@SETTINGS
@given(
    rate=st.sampled_from([0.05, 0.2, 0.5]),
    axis=vec3,
    seed=st.integers(0, 2**31 - 1),
)
def test_moving_ideal_frame_keeps_within_a_rate_tied_tolerance(rate, axis, seed):
    """The cones move at `rate` rad/s while the operator pushes against them: the lag is at
    most about rate/γ (γ = 10 /s), the CBF's steady-state error."""
    rng = np.random.default_rng(seed)
    ax = np.array(axis) + 1e-3
    ax /= np.linalg.norm(ax)
    rc0 = rot(rng.normal(size=3))
    fx = fixture()
    r = rc0
    worst = 0.0
    for k in range(1500):
        rc = so3.matrix_compose(rc0, rot(ax * rate * k * DT))
        ref = so3.matrix_compose(rc, rot(-ax * 1.2))  # far outside, against the motion
        r = fx.step(r, ref, rc, DT).orientation
        worst = max(worst, float((cone_angles(r, rc) - 0.4).max()))
    assert worst <= 1.5 * rate / 10.0 + 1e-3


def test_ideal_frame_points_into_the_body_along_the_rib_and_is_slerp_filtered():
    m = synthetic_model()
    skin = SkinNeighbourhood.build(
        m.skin_vertices, m.skin_faces, m.skin_face_normals, m.rib_direction
    )
    frame = IdealFrame(skin)
    x = tuple(float(c) for c in m.tubes[2].centre_line[40] + np.array([0, -0.012, 0.01]))
    probe_x = (-1.0, 0.0, 0.0)  # against the rib direction's stored sign
    angles = []
    for _ in range(200):
        r = frame.update(x, probe_x, DT)
        angles.append(angle_between(r, so3.to_matrix(frame.target)))
    rc = np.array(r).reshape(3, 3)
    assert rc[2, 2] < -0.9  # z into the body (skin normal is +z here)
    assert rc[:, 0] @ np.array(probe_x) > 0.9  # x along the rib, on the probe's side
    assert np.linalg.det(rc) > 0.999
    assert angles[-1] < 1e-9  # converged to the target


def test_ideal_frame_slerp_step_is_a_rate():
    m = synthetic_model()
    skin = SkinNeighbourhood.build(
        m.skin_vertices, m.skin_faces, m.skin_face_normals, m.rib_direction
    )
    x = tuple(float(c) for c in m.tubes[2].centre_line[40])
    a, b = IdealFrame(skin), IdealFrame(skin)
    start = (0.0, 1.0, 0.0, 0.0)
    a.q, b.q = start, start
    for _ in range(20):
        a.update(x, (1.0, 0.0, 0.0), 0.001)
    for _ in range(10):
        b.update(x, (1.0, 0.0, 0.0), 0.002)
    assert angle_between(so3.to_matrix(a.q), so3.to_matrix(b.q)) < 1e-6  # nlerp tail
