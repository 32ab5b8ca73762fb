"""The SO(3) type's algebra: quaternions and matrices agree, exp and log invert each other
(near 0 and π too), the named products are the products they say, and the bounded and
interpolating steps keep to their bounds."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest

from services.geometry import so3


def random_quats(n: int, seed: int = 3) -> list[so3.Quat]:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return [tuple(row) for row in q.tolist()]


def angle_of(q: so3.Quat) -> float:
    return float(np.linalg.norm(so3.log(q)))


def test_matrix_and_quaternion_round_trip_on_one_hemisphere():
    for q in random_quats(200):
        r = so3.to_matrix_array(q)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)
        back = so3.from_matrix(so3.to_matrix(q))
        assert back[0] >= 0.0
        np.testing.assert_allclose(back, q if q[0] >= 0 else [-c for c in q], atol=1e-12)
        assert so3.from_matrix_array(r) == back
        np.testing.assert_allclose(
            so3.to_matrix_normalising([3.0 * c for c in q]), so3.to_matrix(q), atol=1e-12
        )
        assert so3.z_axis(q) == so3.to_matrix(q)[2::3]


def test_products_are_named_for_what_they_compute():
    qs = random_quats(40)
    for a, b in pairwise(qs):
        ra, rb = so3.to_matrix_array(a), so3.to_matrix_array(b)
        ma, mb = so3.to_matrix(a), so3.to_matrix(b)
        np.testing.assert_allclose(np.reshape(so3.matrix_compose(ma, mb), (3, 3)), ra @ rb)
        assert np.array_equal(np.reshape(so3.transpose(ma), (3, 3)), ra.T)
        np.testing.assert_allclose(
            np.reshape(so3.matrix_transpose_times(ma, mb), (3, 3)), ra.T @ rb, atol=1e-15
        )
        np.testing.assert_allclose(
            np.reshape(so3.matrix_times_transpose(ma, mb), (3, 3)), ra @ rb.T, atol=1e-15
        )
        # compose(a, b) is b, then a: R(a) R(b)
        np.testing.assert_allclose(so3.to_matrix_array(so3.compose(a, b)), ra @ rb, atol=1e-12)
        np.testing.assert_allclose(so3.compose(a, so3.inverse(a)), so3.IDENTITY, atol=1e-15)
        v = (0.3, -1.2, 2.0)
        np.testing.assert_allclose(so3.rotate(a, v), ra @ v, atol=1e-12)


@pytest.mark.parametrize("angle", [0.0, 1e-10, 1e-5, 0.4, 2.0, math.pi - 1e-6, math.pi - 1e-10])
def test_exp_and_log_invert_each_other_near_0_and_pi(angle):
    for axis in np.random.default_rng(7).normal(size=(10, 3)):
        v = tuple((axis / np.linalg.norm(axis) * angle).tolist())
        q = so3.exp(v)
        assert so3.norm(q) == pytest.approx(1.0, abs=1e-15)
        np.testing.assert_allclose(so3.log(q), v, atol=1e-9)
        np.testing.assert_allclose(so3.log([-c for c in q]), v, atol=1e-9)  # the short arc
        m = so3.matrix_exp(v)
        np.testing.assert_allclose(m, so3.to_matrix(q), atol=1e-12)
        np.testing.assert_allclose(so3.matrix_log(m), v, atol=1e-6)
        np.testing.assert_allclose(so3.matrix_log_pinocchio(m), v, atol=1e-6)
        assert so3.angle_between(q, so3.IDENTITY) == pytest.approx(angle, abs=2e-8)


def test_the_error_vector_turns_current_onto_target():
    qs = random_quats(30, seed=5)
    for current, target in pairwise(qs):
        e = so3.error_rotvec(target, current)
        turned = so3.compose(so3.exp(e), current)
        assert so3.angle_between(turned, target) < 1e-7
        assert np.linalg.norm(e) <= math.pi + 1e-12


def test_step_toward_is_bounded_and_lands_on_a_near_target():
    a = so3.IDENTITY
    b = so3.exp((0.0, 1.0, 0.0))
    stepped, limited = so3.step_toward(a, b, 0.1)
    assert limited
    assert so3.angle_between(a, stepped) == pytest.approx(0.1)
    assert so3.angle_between(stepped, b) == pytest.approx(0.9)
    near = so3.exp((0.0, 0.05, 0.0))
    assert so3.step_toward(a, near, 0.1) == (near, False)
    # the short way round, whichever sign the target's quaternion has
    stepped, _ = so3.step_toward(a, [-c for c in b], 0.1)
    assert so3.angle_between(stepped, b) == pytest.approx(0.9)


def test_slerp_runs_at_a_constant_rate_on_the_short_arc():
    q0 = so3.exp((0.2, 0.0, 0.0))
    q1 = so3.exp((0.2, 1.5, 0.0))
    assert so3.angle_between(so3.slerp(q0, q1, 0.0), q0) < 1e-7
    assert so3.angle_between(so3.slerp(q0, q1, 1.0), q1) < 1e-7
    total = so3.angle_between(q0, q1)
    for t in (0.1, 0.25, 0.5, 0.9):
        q = so3.slerp(q0, q1, t)
        assert so3.norm(q) == pytest.approx(1.0)
        assert so3.angle_between(q0, q) == pytest.approx(t * total)
        assert so3.angle_between(q, q1) == pytest.approx((1.0 - t) * total)
    flipped = so3.slerp(q0, [-c for c in q1], 0.5)
    assert so3.angle_between(flipped, so3.slerp(q0, q1, 0.5)) < 1e-7


def test_a_frame_from_z_and_an_x_hint():
    z, hint = (0.0, 0.0, -2.0), (1.0, 0.3, 0.5)
    r = np.reshape(so3.frame_matrix(z, hint), (3, 3))
    np.testing.assert_allclose(r[:, 2], (0.0, 0.0, -1.0))
    np.testing.assert_allclose(r[:, 0], np.array([1.0, 0.3, 0.0]) / math.hypot(1.0, 0.3))
    np.testing.assert_allclose(np.cross(r[:, 2], r[:, 0]), r[:, 1], atol=1e-15)
    np.testing.assert_allclose(so3.to_matrix_array(so3.frame(z, hint)), r, atol=1e-12)
    assert so3.frame_matrix((0.0, 0.0, 0.0), hint) is None
    assert so3.frame_matrix(z, (0.0, 0.0, 3.0)) is None  # the hint along z
    along = so3.to_matrix_array(so3.frame(z, (0.0, 0.0, 3.0)))  # any x normal to z then
    np.testing.assert_allclose(along[:, 2], (0.0, 0.0, -1.0), atol=1e-15)
    np.testing.assert_allclose(along.T @ along, np.eye(3), atol=1e-12)
    with pytest.raises(ValueError):
        so3.frame((0.0, 0.0, 0.0), hint)
    with pytest.raises(ValueError):
        so3.frame((math.nan, 0.0, 1.0), hint)


def test_unit_and_normalise():
    q = (-2.0, 0.0, 2.0, 0.0)
    assert so3.unit(q) == pytest.approx((math.sqrt(0.5), 0.0, -math.sqrt(0.5), 0.0))
    assert so3.normalise(q) == pytest.approx((-math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0))
    assert all(type(c) is float for c in so3.unit(np.array(q)))
    for bad in [(0.0, 0.0, 0.0, 0.0), (math.nan, 0.0, 0.0, 1.0), (math.inf, 0.0, 0.0, 0.0)]:
        with pytest.raises(ValueError):
            so3.unit(bad)
