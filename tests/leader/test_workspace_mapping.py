"""Device ↔ robot: indexing, scale, view rotation, clutch without jumps, wrench back."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.geometry import so3
from services.leader.workspace_mapping import WorkspaceMapping

QUARTER_TURN_Z = so3.exp((0.0, 0.0, math.pi / 2))
TCP_P = (0.6, 0.1, 0.4)
TCP_Q = so3.exp((0.0, math.pi / 2, 0.0))


def same_rotation(a, b) -> bool:
    return so3.angle_between(a, b) < 8e-5


def test_the_index_pose_maps_to_the_robot_tcp():
    m = WorkspaceMapping(scale=2.0, view_rotation=QUARTER_TURN_Z)
    m.index(TCP_P, TCP_Q, (0.01, -0.02, 0.03), so3.exp((0.1, 0.0, 0.0)))
    p, q = m.to_robot((0.01, -0.02, 0.03), so3.exp((0.1, 0.0, 0.0)))
    np.testing.assert_allclose(p, TCP_P, atol=1e-12)
    assert same_rotation(q, TCP_Q)


def test_motion_is_scaled_and_turned_into_the_base_frame():
    m = WorkspaceMapping(scale=2.0, view_rotation=QUARTER_TURN_Z)
    m.index(TCP_P, TCP_Q, (0.0, 0.0, 0.0), so3.IDENTITY)
    p, _ = m.to_robot((0.01, 0.0, 0.0), so3.IDENTITY)  # 1 cm along the device's x
    np.testing.assert_allclose(p - np.array(TCP_P), (0.0, 0.02, 0.0), atol=1e-12)  # 2 cm along y
    # a device rotation about its x is a robot rotation about base y, unscaled
    _, q = m.to_robot((0.0, 0.0, 0.0), so3.exp((0.2, 0.0, 0.0)))
    turn = so3.log(so3.compose(q, so3.inverse(TCP_Q)))
    np.testing.assert_allclose(turn, (0.0, 0.2, 0.0), atol=1e-12)


def test_to_device_inverts_to_robot():
    m = WorkspaceMapping(scale=0.5, view_rotation=so3.exp((0.3, -0.2, 1.0)))
    m.index(TCP_P, TCP_Q, (0.1, 0.0, -0.1), so3.exp((0.0, 0.4, 0.0)))
    rng = np.random.default_rng(0)
    for _ in range(20):
        p = rng.normal(0.0, 0.2, 3)
        q = so3.exp(rng.normal(0.0, 1.0, 3))
        dp, dq = m.to_device(p, q)
        rp, rq = m.to_robot(dp, dq)
        np.testing.assert_allclose(rp, p, atol=1e-12)
        assert same_rotation(rq, q)


def test_while_clutched_the_robot_stays_and_on_release_it_resumes_without_a_jump():
    m = WorkspaceMapping()
    m.index(TCP_P, TCP_Q, (0.0, 0.0, 0.0), so3.IDENTITY)
    before, q_before = m.to_robot((0.02, 0.0, 0.0), so3.IDENTITY)
    # clutch: the hand goes back 5 cm and turns; the robot holds
    for x in np.linspace(0.02, -0.03, 20):
        held, q_held = m.to_robot((x, 0.01, 0.0), so3.exp((0.0, 0.0, 0.3)), clutched=True)
        np.testing.assert_allclose(held, before)
        assert same_rotation(q_held, q_before)
    released, q_released = m.to_robot((-0.03, 0.01, 0.0), so3.exp((0.0, 0.0, 0.3)))
    np.testing.assert_allclose(released, before, atol=1e-12)
    assert same_rotation(q_released, q_before)
    moved, _ = m.to_robot((-0.02, 0.01, 0.0), so3.exp((0.0, 0.0, 0.3)))
    np.testing.assert_allclose(moved - before, (0.01, 0.0, 0.0), atol=1e-12)


def test_a_base_frame_wrench_is_turned_into_the_device_frame_and_scaled():
    m = WorkspaceMapping(view_rotation=QUARTER_TURN_Z, force_scale=0.5, torque_scale=2.0)
    w = m.wrench_to_device((0.0, 4.0, 0.0, 0.0, 0.0, 0.1))  # along base y = device x
    np.testing.assert_allclose(w, (2.0, 0.0, 0.0, 0.0, 0.0, 0.2), atol=1e-12)


def test_the_scale_must_be_positive():
    with pytest.raises(ValueError):
        WorkspaceMapping(scale=0.0)
