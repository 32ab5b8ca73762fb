"""The hand model yields to rendered wrenches; minimum-jerk moves; tremor and drift sizes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.geometry import so3
from services.leader.hand_drift import HandDrift
from services.leader.hand_model import HandImpedance, HandModel
from services.leader.hand_tremor import HandTremor
from services.leader.minimum_jerk import PEAK_TO_MEAN_SPEED, MinimumJerkMove, move_duration
from services.leader.operator_profile import preset


@pytest.mark.parametrize("name", ["expert", "naive"])
def test_a_constant_force_displaces_the_hand_by_f_over_k_along_the_force(name):
    imp = preset(name).hand
    hand = HandModel(imp, (0.1, 0.2, 0.3))
    force = np.array([2.0, -1.0, 0.5])
    for _ in range(3000):
        hand.step((0.1, 0.2, 0.3), so3.IDENTITY, (*force, 0.0, 0.0, 0.0), 0.001)
    displacement = hand.position - np.array([0.1, 0.2, 0.3])
    np.testing.assert_allclose(displacement, force / imp.stiffness_n_per_m, rtol=1e-3, atol=1e-7)
    assert np.linalg.norm(hand.velocity) < 1e-5


def test_a_constant_torque_turns_the_hand_by_tau_over_k_about_its_axis():
    imp = HandImpedance()
    hand = HandModel(imp)
    torque = np.array([0.0, 0.05, 0.02])
    for _ in range(3000):
        hand.step((0, 0, 0), so3.IDENTITY, (0.0, 0.0, 0.0, *torque), 0.001)
    turned = np.array(so3.log(hand.orientation))
    np.testing.assert_allclose(turned, torque / imp.rot_stiffness_nm_per_rad, rtol=0.02, atol=1e-5)


def test_the_hand_follows_its_intent_and_stays_stable_with_irregular_steps():
    hand = HandModel(HandImpedance())
    rng = np.random.default_rng(0)
    target_q = so3.exp((0.0, 0.3, 0.0))
    for _ in range(400):
        hand.step((0.05, 0.0, 0.0), target_q, (0.0,) * 6, float(rng.uniform(0.0005, 0.02)))
    np.testing.assert_allclose(hand.position, (0.05, 0.0, 0.0), atol=1e-5)
    assert so3.angle_between(hand.orientation, target_q) < 2.8e-4


def test_a_minimum_jerk_move_starts_and_ends_at_rest_on_its_endpoints():
    q1 = so3.exp((0.0, 0.0, 1.0))
    move = MinimumJerkMove((0, 0, 0), so3.IDENTITY, (0.3, 0.0, -0.1), q1, t0_s=2.0, duration_s=3.0)
    p, q = move.pose(2.0)
    np.testing.assert_allclose(p, 0.0, atol=1e-12)
    p, q = move.pose(5.0)
    np.testing.assert_allclose(p, (0.3, 0.0, -0.1), atol=1e-12)
    assert so3.angle_between(q, q1) < 2.8e-3
    for t in (2.0, 5.0, 1.0, 9.0):
        v, w = move.velocity(t)
        assert np.linalg.norm(v) == 0.0 and np.linalg.norm(w) == 0.0
    v_mid, w_mid = move.velocity(3.5)
    mean = math.dist((0, 0, 0), (0.3, 0.0, -0.1)) / 3.0
    assert np.linalg.norm(v_mid) == pytest.approx(PEAK_TO_MEAN_SPEED * mean)
    assert np.linalg.norm(w_mid) == pytest.approx(PEAK_TO_MEAN_SPEED * 1.0 / 3.0)
    # orientation and position travel the same fraction of their way
    p, q = move.pose(2.6)
    fraction = np.linalg.norm(p) / math.dist((0, 0, 0), (0.3, 0.0, -0.1))
    assert np.linalg.norm(so3.log(q)) == pytest.approx(fraction * 1.0)
    assert move.finished(5.0) and not move.finished(4.99)


def test_move_duration_is_set_by_the_slower_part():
    assert move_duration(0.16, 0.1, 0.08, 0.5) == pytest.approx(2.0)
    assert move_duration(0.01, 1.2, 0.08, 0.6) == pytest.approx(2.0)
    assert move_duration(0.0, 0.0, 0.08, 0.6) == pytest.approx(0.3)


def test_tremor_of_the_free_hand_has_the_profile_size_and_band():
    imp = preset("expert").hand
    tremor = HandTremor(0.0002, (8.0, 12.0), imp, np.random.default_rng(1))
    hand = HandModel(imp)
    xs = []
    for k in range(20000):
        hand.step((0, 0, 0), so3.IDENTITY, (*tremor.force(k / 1000), 0, 0, 0), 0.001)
        if k >= 4000:
            xs.append(hand.position.copy())
    xs = np.array(xs)
    rms = np.sqrt((xs**2).mean(axis=0))
    np.testing.assert_allclose(rms, 0.0002, rtol=0.25)
    spectrum = np.abs(np.fft.rfft(xs[:, 0]))
    peak_hz = np.fft.rfftfreq(len(xs), 0.001)[np.argmax(spectrum)]
    assert 8.0 <= peak_hz <= 12.0


def test_drift_is_seeded_slow_and_of_the_profile_size():
    a, b = (HandDrift(0.002, 5.0, np.random.default_rng(7)) for _ in range(2))
    xs = np.array([a.step(0.01).copy() for _ in range(40_000)])  # 400 s
    for _ in range(40_000):
        last = b.step(0.01)
    np.testing.assert_array_equal(xs[-1], last)
    assert xs.std() == pytest.approx(0.002, rel=0.25)
    assert np.abs(np.diff(xs, axis=0)).max() < 2e-4  # slow: under 20 mm/s, 4 mm/s typical
