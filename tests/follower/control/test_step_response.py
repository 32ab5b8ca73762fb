"""A small reference step in free space follows the second-order response that K, ξ = 1 and
Λ(q₀) predict, and null-space motion leaves the TCP where it is."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from services.follower.control.impedance_controller import (
    CartesianImpedanceController,
    double_diagonalisation_damping,
    modal_frequencies,
)
from services.follower.core.workspace import PROBE_FACING_PATIENT
from services.follower.simulation.sim_robot import SimRobot

from ..loops import run_impedance

STEP_M = 0.005  # 5 N at 1000 N/m: below the 10 N force limit
CYCLES = 900
DT = 0.001


def predicted_response(controller, dynamics, step: np.ndarray, times: np.ndarray) -> np.ndarray:
    """TCP displacement of Λ ẍ̃ + D ẋ̃ + K x̃ = 0 from x̃(0) = step (6-D, Λ and D frozen at q₀)."""
    lam = dynamics.task_inertia
    damping = double_diagonalisation_damping(controller.stiffness, dynamics, 1.0)
    lam_inv = np.linalg.inv(lam)
    a = np.block([[np.zeros((6, 6)), np.eye(6)],
                  [-lam_inv @ np.diag(controller.stiffness), -lam_inv @ damping]])
    z0 = np.concatenate([step, np.zeros(6)])
    transition = expm(a * DT)
    z, out = z0, []
    for _ in times:
        out.append(step[:3] - z[:3])
        z = transition @ z
    return np.array(out)


def overshoot_and_settling(displacement: np.ndarray, step: float) -> tuple[float, float]:
    overshoot = max(displacement.max() / step - 1.0, 0.0)
    outside = np.flatnonzero(np.abs(displacement - step) > 0.02 * step)
    settling = (outside[-1] + 1) * DT if len(outside) else 0.0
    return overshoot, settling


@pytest.mark.parametrize("axis", [0, 2])
def test_step_response_matches_the_impedance_prediction(model, scene, q_home, axis):
    """Tolerances: overshoot within 2 points of the prediction (ξ = 1: about 0), 2 %
    settling time within 15 %, RMS trajectory error under 3 % of the step."""
    sim = SimRobot(scene, q0=q_home)
    controller = CartesianImpedanceController(model.tau_limit, q_home)  # null target = q₀
    dynamics = model.compute(q_home, np.zeros(7))
    start = dynamics.tcp_position.copy()
    direction = np.eye(3)[axis]
    reference = start + STEP_M * direction
    run = run_impedance(sim, model, controller, lambda _k: (reference, PROBE_FACING_PATIENT),
                        CYCLES)
    # the TCP pose recorded at cycle k is the state before step k, i.e. at t = k·DT
    simulated = (run["tcp"][:, :3] - start) @ direction
    times = np.arange(CYCLES) * DT
    predicted = predicted_response(
        controller, dynamics, np.concatenate([STEP_M * direction, np.zeros(3)]), times
    ) @ direction
    sim_os, sim_ts = overshoot_and_settling(simulated, STEP_M)
    pred_os, pred_ts = overshoot_and_settling(predicted, STEP_M)
    omega = modal_frequencies(controller.stiffness, dynamics)
    rms = np.sqrt(np.mean((simulated - predicted) ** 2))
    print(f"axis {axis}: overshoot {sim_os:.2%} (pred {pred_os:.2%}), settling "
          f"{sim_ts * 1e3:.0f} ms (pred {pred_ts * 1e3:.0f} ms), rms {rms / STEP_M:.2%}, "
          f"modal ω {np.round(omega, 1)} rad/s")
    assert abs(sim_os - pred_os) <= 0.02
    assert sim_ts == pytest.approx(pred_ts, rel=0.15)
    assert rms <= 0.03 * STEP_M


def test_nullspace_torque_produces_no_tcp_acceleration(model):
    """Algebra of the projector at random q: J M⁻¹ (I − Jᵀ Λ J M⁻¹) τ₀ = 0, while the raw τ₀
    would accelerate the TCP."""
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = rng.uniform(model.q_lower, model.q_upper) * 0.8
        dyn = model.compute(q, np.zeros(7))
        tau0 = rng.normal(size=7)
        projected = tau0 - dyn.jacobian.T @ (dyn.jacobian_bar_t @ tau0)
        accel = dyn.jacobian @ dyn.mass_matrix_inv @ projected
        raw = dyn.jacobian @ dyn.mass_matrix_inv @ tau0
        assert np.linalg.norm(accel) <= 1e-6 * np.linalg.norm(raw)


def test_nullspace_motion_does_not_disturb_the_tcp(model, scene, q_home):
    """Pull the null-space target 0.4 rad away on joint 3: the elbow swings by ~0.2 rad in
    1 s while the TCP holds within 1 mm and 5 mrad. (Not zero: the law compensates C q̇ in
    joint space, not the task-space term Λ J̇ q̇ that the self-motion excites.)"""
    sim = SimRobot(scene, q0=q_home)
    target = q_home.copy()
    target[2] += 0.4
    controller = CartesianImpedanceController(model.tau_limit, target)
    position, rotation = model.tcp_pose(q_home)
    run = run_impedance(sim, model, controller, lambda _k: (position, rotation), 1000)
    q_end = sim.read_state().q
    travel = np.abs(q_end - q_home).max()
    drift = np.linalg.norm(run["tcp"][:, :3] - position, axis=1).max()
    tilt = np.arccos(np.clip(run["tcp"][:, 3:] @ rotation[:, 2], -1, 1)).max()
    print(f"null-space travel {travel:.3f} rad, TCP drift {drift * 1e3:.3f} mm, "
          f"tilt {tilt * 1e3:.2f} mrad")
    assert travel > 0.1
    assert drift < 1e-3
    assert tilt < 5e-3
