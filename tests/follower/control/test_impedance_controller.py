"""The control law against its formula: damping design, force limit frames, torque limits."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import eigh

from services.follower.control.impedance_controller import (
    CartesianImpedanceController,
    ImpedanceParameters,
    double_diagonalisation_damping,
)
from services.geometry.so3 import to_matrix_array


@pytest.fixture
def state(model, q_home):
    rng = np.random.default_rng(8)
    dq = rng.uniform(-0.05, 0.05, 7)
    return model.compute(q_home + rng.uniform(-0.2, 0.2, 7), dq)


def test_damping_is_critical_in_every_generalised_mode(state):
    """Vᵀ D V = diag(2ξ√wᵢ) for the generalised eigenvectors (K V = Λ V W, Vᵀ Λ V = I)."""
    stiffness = np.array([1000.0] * 3 + [30.0] * 3)
    damping = double_diagonalisation_damping(stiffness, state, 0.7)
    w, v = eigh(np.diag(stiffness), state.task_inertia)
    np.testing.assert_allclose(v.T @ damping @ v, np.diag(2 * 0.7 * np.sqrt(w)),
                               atol=1e-6 * np.sqrt(w).max())
    np.testing.assert_allclose(damping, damping.T, atol=1e-9)


def test_torque_is_the_paper_law(model, state):
    controller = CartesianImpedanceController.for_model(model)
    reference_p = state.tcp_position + np.array([0.002, -0.001, 0.003])
    reference_r = to_matrix_array((np.cos(0.02), 0.0, np.sin(0.02), 0.0)) @ state.tcp_rotation
    out = controller.compute(state, reference_p, reference_r)
    k = controller.stiffness
    error = np.concatenate([reference_p - state.tcp_position,
                            pin.log3(reference_r @ state.tcp_rotation.T)])
    assert np.linalg.norm(error[3:]) == pytest.approx(0.04)  # SO(3) log: 2 × 0.02 rad
    wrench = k * error - double_diagonalisation_damping(k, state, 1.0) @ state.tcp_twist
    p = ImpedanceParameters()
    tau0 = p.nullspace_stiffness * (model.q_middle - state.q) - p.nullspace_damping * state.dq
    minv = np.linalg.inv(state.mass_matrix)
    projector = np.eye(7) - state.jacobian.T @ state.task_inertia @ state.jacobian @ minv
    expected = state.jacobian.T @ wrench + projector @ tau0 + state.nonlinear_effects
    assert not out.force_limited
    np.testing.assert_allclose(out.wrench_command, wrench, atol=1e-9)
    np.testing.assert_allclose(out.torque, expected, atol=1e-8)


@pytest.mark.parametrize("frame", ["base", "tool"])
def test_force_limit_per_axis_in_the_chosen_frame(model, state, frame):
    controller = CartesianImpedanceController.for_model(
        model, ImpedanceParameters(force_limit_frame=frame))
    out = controller.compute(state, state.tcp_position + np.array([0.03, 0.02, -0.05]),
                             state.tcp_rotation)
    force = out.wrench_command[:3]
    components = force if frame == "base" else state.tcp_rotation.T @ force
    assert out.force_limited
    assert np.abs(components).max() == pytest.approx(10.0)
    assert np.all(np.abs(components) <= 10.0 + 1e-9)


def test_joint_torque_limits_are_respected(model, state):
    controller = CartesianImpedanceController.for_model(
        model, ImpedanceParameters(max_force_per_axis=1e6, torque_limit_scale=0.1))
    out = controller.compute(state, state.tcp_position + np.array([0.5, 0.5, 0.5]),
                             state.tcp_rotation)
    assert out.torque_limited
    assert np.all(np.abs(out.torque) <= 0.1 * model.tau_limit + 1e-12)


def test_zero_rotational_stiffness_stays_finite(model, state):
    controller = CartesianImpedanceController.for_model(
        model, ImpedanceParameters(rotational_stiffness=0.0))
    out = controller.compute(state, state.tcp_position, state.tcp_rotation)
    assert np.all(np.isfinite(out.torque))
