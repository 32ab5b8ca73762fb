"""The compiled kernels against the numpy/LAPACK formulation they replaced (kept here as the
reference): same dynamics terms, same control law, same observer, to ~1e-9."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import lapack

from services.follower.control import impedance_kernel
from services.follower.control.impedance_controller import (
    CartesianImpedanceController,
    ImpedanceParameters,
)
from services.follower.control.robot_model import RobotDynamics, RobotModel
from services.follower.control.wrench_estimator import MomentumObserver
from services.geometry import so3_kernel
from services.geometry.so3 import to_matrix_array

RTOL = 1e-9


def reference_dynamics(model: RobotModel, q: np.ndarray, dq: np.ndarray) -> RobotDynamics:
    """RobotModel.compute as numpy and LAPACK calls (the formulation before the kernel)."""
    frame = model.jacobian_frame
    jac = pin.computeFrameJacobian(model.model, model.data, q, model.tcp_frame_id, frame)
    mass = pin.crba(model.model, model.data, q)
    nle = pin.nonLinearEffects(model.model, model.data, q, dq)
    chol_m, info = lapack.dpotrf(mass, lower=1, clean=1)
    assert info == 0
    chol_m_inv, _ = lapack.dtrtri(chol_m, lower=1)
    x = chol_m_inv @ jac.T
    task_inv = x.T @ x
    task_inv.flat[::7] += model.singularity_damping
    chol, info = lapack.dpotrf(task_inv, lower=1, clean=1)
    assert info == 0
    chol_inv, _ = lapack.dtrtri(chol, lower=1)
    task_inertia = chol_inv.T @ chol_inv
    placement = model.data.oMf[model.tcp_frame_id]
    return RobotDynamics(
        q, dq, mass, chol_m_inv, nle, jac, placement.translation.copy(),
        placement.rotation.copy(), jac @ dq, task_inertia, chol_inv.T, chol,
        task_inertia @ x.T @ chol_m_inv,
    )  # fmt: skip


def reference_law(
    controller: CartesianImpedanceController,
    dyn: RobotDynamics,
    reference_p: np.ndarray,
    reference_r: np.ndarray,
    reference_twist: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool, bool]:
    """CartesianImpedanceController.compute as numpy and LAPACK calls."""
    p = controller.parameters
    k = controller.stiffness
    error = np.concatenate(
        [reference_p - dyn.tcp_position, pin.log3(reference_r @ dyn.tcp_rotation.T)]
    )
    error_rate = -dyn.tcp_twist if reference_twist is None else reference_twist - dyn.tcp_twist
    scaled = (2.0 * p.damping_ratio * np.sqrt(k))[:, None] * dyn.task_inertia_inv_chol
    w, v, info = lapack.dsyev(scaled.T @ scaled)
    assert info == 0
    bv = dyn.task_inertia_sqrt @ v

    def limit(wrench: np.ndarray) -> bool:
        rotation = np.eye(3) if p.force_limit_frame == "base" else dyn.tcp_rotation
        local = rotation.T @ wrench[:3]
        if np.abs(local).max() <= p.max_force_per_axis:
            return False
        wrench[:3] = rotation @ np.clip(local, -p.max_force_per_axis, p.max_force_per_axis)
        return True

    wrench = k * error
    spring_limited = limit(wrench)
    wrench += (bv * np.sqrt(np.abs(w))) @ (bv.T @ error_rate)
    force_limited = limit(wrench) or spring_limited
    tau0 = (
        p.nullspace_stiffness * (controller.nullspace_target - dyn.q) - p.nullspace_damping * dyn.dq
    )
    tau = dyn.jacobian.T @ (wrench - dyn.jacobian_bar_t @ tau0) + tau0 + dyn.nonlinear_effects
    clipped = np.clip(tau, -controller.tau_limit, controller.tau_limit)
    return clipped, wrench, error, force_limited, bool(np.any(clipped != tau))


def close(actual: np.ndarray, expected: np.ndarray) -> None:
    np.testing.assert_allclose(
        actual, expected, rtol=0, atol=RTOL * max(1.0, np.abs(expected).max())
    )


@pytest.fixture(scope="module")
def states(model: RobotModel, q_home: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(3)
    out = [(q_home, np.zeros(7))]
    out += [(q_home + rng.uniform(-0.8, 0.8, 7), rng.uniform(-1.0, 1.0, 7)) for _ in range(40)]
    return out


def test_task_space_terms_match_lapack(model: RobotModel, states):
    for q, dq in states:
        dyn = model.compute(q, dq)
        ref = reference_dynamics(model, q, dq)
        for name in (
            "mass_matrix", "mass_matrix_inv_chol", "nonlinear_effects", "jacobian",
            "tcp_position", "tcp_rotation", "tcp_twist", "task_inertia", "task_inertia_sqrt",
            "task_inertia_inv_chol", "jacobian_bar_t",
        ):  # fmt: skip
            close(getattr(dyn, name), getattr(ref, name))
        # the upper triangles of the Cholesky factors are zero, as LAPACK's with clean=1
        assert not np.triu(dyn.task_inertia_inv_chol, 1).any()
        assert not np.triu(dyn.mass_matrix_inv_chol, 1).any()


def test_not_positive_definite_raises():
    status = impedance_kernel.task_space_terms(
        -np.eye(7), np.eye(6, 7), np.zeros(7), 0.0, np.eye(4), *_outputs()
    )
    assert status == impedance_kernel.MASS_NOT_PD
    status = impedance_kernel.task_space_terms(
        np.eye(7), np.zeros((6, 7)), np.zeros(7), 0.0, np.eye(4), *_outputs()
    )
    assert status == impedance_kernel.TASK_NOT_PD


def _outputs() -> tuple[np.ndarray, ...]:
    return (
        np.empty(3), np.empty((3, 3)), np.empty((7, 7)), np.empty((6, 6)), np.empty((6, 6)),
        np.empty((6, 6)), np.empty((6, 7)), np.empty(6),
    )  # fmt: skip


@pytest.mark.parametrize(
    "parameters",
    [
        ImpedanceParameters(),
        ImpedanceParameters(force_limit_frame="tool"),
        ImpedanceParameters(damping_ratio=0.7, rotational_stiffness=0.0),
        ImpedanceParameters(max_force_per_axis=1e6, torque_limit_scale=0.1),
    ],
)
def test_control_law_matches_numpy(model: RobotModel, states, parameters):
    controller = CartesianImpedanceController.for_model(model, parameters)
    rng = np.random.default_rng(5)
    for i, (q, dq) in enumerate(states):
        dyn = model.compute(q, dq)
        angle = rng.uniform(-3.1, 3.1)  # up to near π: the log's far branch
        axis = rng.normal(size=3)
        axis *= np.sin(0.5 * angle) / np.linalg.norm(axis)
        reference_r = to_matrix_array((np.cos(0.5 * angle), *axis)) @ dyn.tcp_rotation
        reference_p = dyn.tcp_position + rng.uniform(-0.03, 0.03, 3) * (i % 3)
        twist = None if i % 2 else rng.uniform(-0.1, 0.1, 6)
        out = controller.compute(dyn, reference_p, reference_r, twist)
        torque, wrench, error, force_limited, torque_limited = reference_law(
            controller, dyn, reference_p, reference_r, twist
        )
        close(out.pose_error, error)
        close(out.wrench_command, wrench)
        close(out.torque, torque)
        assert (out.force_limited, out.torque_limited) == (force_limited, torque_limited)


def test_observer_matches_numpy(model: RobotModel, states):
    observer = MomentumObserver(7, gain=80.0)
    integral, external, p0, mass_prev, drive_prev = np.zeros(7), np.zeros(7), None, None, None
    rng = np.random.default_rng(9)
    for q, dq in states:
        dyn = model.compute(q, dq)
        tau = rng.uniform(-5.0, 5.0, 7)
        got = observer.update(dyn, tau)
        # the numpy formulation
        momentum = dyn.mass_matrix @ dq
        if p0 is None:
            p0, mass_prev = momentum, dyn.mass_matrix
        else:
            integral += 1e-3 * (drive_prev + external)
            external = 80.0 * (momentum - p0 - integral)
        drive_prev = tau + (momentum - mass_prev @ dq) * 1e3 - dyn.nonlinear_effects
        mass_prev = dyn.mass_matrix
        close(got, external)
        close(observer.tcp_wrench(dyn), dyn.jacobian_bar_t @ external)


def test_one_compiled_specialisation_per_kernel(model: RobotModel, sim):
    """Every caller reaches the kernels with the types of the warm-up: nothing compiles in
    the 1 kHz loop."""
    from services.follower.core.follower_core import FollowerCore

    core = FollowerCore(sim, model)
    for k in range(5):
        core.cycle((k + 1) * 1_000_000)
    for kernel in (
        impedance_kernel.task_space_terms,
        impedance_kernel.impedance_law,
        impedance_kernel.momentum_observer_step,
        so3_kernel.to_matrix_into,
        impedance_kernel.flange_wrench_at_tcp,
    ):
        assert len(kernel.signatures) == 1, kernel.signatures


@pytest.mark.parametrize("case", ["random", "repeated", "zero_rows", "diagonal"])
def test_symmetric_eigen_decomposes(case):
    """v diag(w) vᵀ = a with v orthonormal, eigenvalues as LAPACK's, also for repeated
    eigenvalues and the zero rows of a zero stiffness."""
    rng = np.random.default_rng(4)
    x = rng.normal(size=(6, 6))
    a = x @ x.T
    if case == "repeated":
        q, _ = np.linalg.qr(x)
        a = q @ np.diag([1.0, 1.0, 1.0, 5.0, 5.0, 1e-3]) @ q.T
    elif case == "zero_rows":
        a[3:, :] = 0.0
        a[:, 3:] = 0.0
    elif case == "diagonal":
        a = np.diag([3.0, 1.0, 2.0, 0.0, 7.0, 7.0])
    w, v = np.empty(6), np.empty((6, 6))
    impedance_kernel.symmetric_eigen(a.copy(), w, v)
    close(v @ np.diag(w) @ v.T, a)
    close(v.T @ v, np.eye(6))
    close(np.sort(w), np.linalg.eigvalsh(a))


def test_flange_wrench_is_the_tool_balance(sim):
    """The compiled F/T reduction against the formula, on a pressing probe's readings."""
    sim.data.sensordata[:] = np.random.default_rng(6).normal(size=sim.data.sensordata.size)
    s = sim.scene
    rotation = sim.data.site_xmat[s.flange_site].reshape(3, 3)
    force = rotation @ sim.data.sensordata[s.force_sensor_adr : s.force_sensor_adr + 3]
    torque = rotation @ sim.data.sensordata[s.torque_sensor_adr : s.torque_sensor_adr + 3]
    tcp = sim.data.site_xpos[s.tcp_site]
    weight = sim.tool_mass_kg * np.asarray(sim.model.opt.gravity)
    moment = (
        -torque
        - np.cross(sim.data.site_xpos[s.flange_site] - tcp, force)
        - np.cross(sim.data.subtree_com[s.tool_body] - tcp, weight)
    )
    close(sim.flange_wrench_at_tcp(), np.concatenate([-force - weight, moment]))
