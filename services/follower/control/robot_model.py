"""Pinocchio control model of the iiwa + probe: everything the controller needs per cycle.

One call to `RobotModel.compute(q, dq)` returns a `RobotDynamics` snapshot (M, M⁻¹, g,
Coriolis, TCP pose, 6×7 Jacobian in LOCAL_WORLD_ALIGNED, task-space inertia Λ). It is
written for a 1 kHz loop: preallocated Pinocchio data and one compiled kernel for the rest.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from services.follower.control.impedance_kernel import MASS_NOT_PD, TASK_NOT_PD, task_space_terms
from services.follower.control.robot_description import TCP_FRAME, URDF_PATH


@dataclass(slots=True)
class RobotDynamics:
    """Dynamics at one (q, dq), in the robot base frame; twists are [linear; angular]."""

    q: np.ndarray
    dq: np.ndarray
    mass_matrix: np.ndarray
    mass_matrix_inv_chol: np.ndarray
    """Lm⁻¹ for M = Lm Lmᵀ, so M⁻¹ = Lm⁻ᵀ Lm⁻¹ (see `mass_matrix_inv`)."""
    nonlinear_effects: np.ndarray
    """C(q, dq) dq + g(q): what the controller compensates (RNEA with zero acceleration)."""
    jacobian: np.ndarray
    tcp_position: np.ndarray
    tcp_rotation: np.ndarray
    tcp_twist: np.ndarray
    task_inertia: np.ndarray
    """Λ(q) = (J M⁻¹ Jᵀ)⁻¹, regularised near singularities."""
    task_inertia_sqrt: np.ndarray
    """B with Λ = B Bᵀ (B = L⁻ᵀ for J M⁻¹ Jᵀ = L Lᵀ), for double diagonalisation."""
    task_inertia_inv_chol: np.ndarray
    """L, lower Cholesky factor of J M⁻¹ Jᵀ (so B⁻¹ = Lᵀ)."""
    jacobian_bar_t: np.ndarray
    """J̄ᵀ = Λ J M⁻¹ (6×N), J̄ the dynamically consistent inverse of J: maps joint torques to
    the TCP wrench and gives the null-space projector I − Jᵀ J̄ᵀ."""

    @property
    def mass_matrix_inv(self) -> np.ndarray:
        return self.mass_matrix_inv_chol.T @ self.mass_matrix_inv_chol


class RobotModel:
    """The URDF loaded into Pinocchio with the TCP frame; joint limits from the URDF."""

    def __init__(
        self,
        urdf_path: Path | str = URDF_PATH,
        tcp_frame: str = TCP_FRAME,
        armature: float | np.ndarray = 0.0,
        singularity_damping: float = 1e-6,
    ) -> None:
        self.model = pin.buildModelFromUrdf(str(urdf_path))
        self.model.armature = np.broadcast_to(
            np.asarray(armature, dtype=float), (self.model.nv,)
        ).copy()
        self.data = self.model.createData()
        self.tcp_frame_id = self.model.getFrameId(tcp_frame)
        self.singularity_damping = singularity_damping
        self.n_joints = self.model.nv
        self.q_lower = np.array(self.model.lowerPositionLimit, dtype=float)
        self.q_upper = np.array(self.model.upperPositionLimit, dtype=float)
        self.q_middle = 0.5 * (self.q_lower + self.q_upper)
        self.dq_limit = np.array(self.model.velocityLimit, dtype=float)
        self.tau_limit = np.array(self.model.effortLimit, dtype=float)
        self._eye6 = np.eye(6)
        self._frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._tcp_placement = self.data.oMf[self.tcp_frame_id]
        """A reference into Data (updated in place by the kinematics), not a copy."""
        self.compute(self.q_middle, np.zeros(self.n_joints))  # warm-up: compile/load kernel

    @property
    def jacobian_frame(self) -> pin.ReferenceFrame:
        """The frame of the TCP Jacobians: LOCAL_WORLD_ALIGNED (base axes, at the TCP)."""
        return self._frame

    def compute(self, q: np.ndarray, dq: np.ndarray) -> RobotDynamics:
        """All per-cycle dynamics at (q, dq) (~18 µs on the 2-core dev VM).

        Three Pinocchio calls (~6 µs), then the factorisations and products in one compiled
        kernel (`impedance_kernel.task_space_terms`): through numpy/LAPACK wrappers they cost
        ~40 µs of call overhead. M = Lm Lmᵀ gives M⁻¹ = Lm⁻ᵀ Lm⁻¹ and J M⁻¹ Jᵀ = XᵀX with
        X = Lm⁻¹ Jᵀ; J M⁻¹ Jᵀ = L Lᵀ gives Λ = L⁻ᵀ L⁻¹.
        """
        model, data = self.model, self.data
        q = np.ascontiguousarray(q, dtype=float)
        dq = np.ascontiguousarray(dq, dtype=float)
        # one call: forward kinematics, the frame's Jacobian and data.oMf[tcp]
        # Pinocchio returns C-contiguous copies (not views of Data) and, in 4.x, fills both
        # triangles of M
        jac = pin.computeFrameJacobian(model, data, q, self.tcp_frame_id, self._frame)
        mass = pin.crba(model, data, q)
        nle = pin.nonLinearEffects(model, data, q, dq)
        n, empty = self.n_joints, np.empty
        position, rotation = empty(3), empty((3, 3))
        chol_m_inv, chol, sqrt_lambda = empty((n, n)), empty((6, 6)), empty((6, 6))
        task_inertia, jbar_t, twist = empty((6, 6)), empty((6, n)), empty(6)
        status = task_space_terms(
            mass,
            jac,
            dq,
            self.singularity_damping,
            self._tcp_placement.homogeneous,  # one conversion instead of two
            position,
            rotation,
            chol_m_inv,
            chol,
            sqrt_lambda,
            task_inertia,
            jbar_t,
            twist,
        )
        if status == MASS_NOT_PD:
            raise np.linalg.LinAlgError("mass matrix is not positive definite")
        if status == TASK_NOT_PD:
            raise np.linalg.LinAlgError("J M⁻¹ Jᵀ is not positive definite")
        return RobotDynamics(
            q,
            dq,
            mass,
            chol_m_inv,
            nle,
            jac,
            position,
            rotation,
            twist,
            task_inertia,
            sqrt_lambda,
            chol,
            jbar_t,
        )

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """g(q), generalised gravity torques."""
        return pin.computeGeneralizedGravity(self.model, self.data, np.asarray(q, float)).copy()

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        return pin.crba(self.model, self.data, np.asarray(q, float)).copy()

    def coriolis_matrix(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """C(q, dq) with Ṁ = C + Cᵀ (Pinocchio's factorisation), for checks and observers."""
        return pin.computeCoriolisMatrix(
            self.model, self.data, np.asarray(q, float), np.asarray(dq, float)
        ).copy()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """6×N TCP Jacobian in LOCAL_WORLD_ALIGNED ([v; ω] in the base frame)."""
        return pin.computeFrameJacobian(
            self.model, self.data, np.asarray(q, float), self.tcp_frame_id, self._frame
        ).copy()

    def tcp_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """TCP position and rotation matrix in the base frame (kinematics only)."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        placement = self.data.oMf[self.tcp_frame_id]
        return placement.translation.copy(), placement.rotation.copy()

    def frame_pose(self, q: np.ndarray, frame: str) -> tuple[np.ndarray, np.ndarray]:
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        placement = self.data.oMf[self.model.getFrameId(frame)]
        return placement.translation.copy(), placement.rotation.copy()

    def inverse_kinematics(
        self,
        position: np.ndarray,
        rotation: np.ndarray,
        q_start: np.ndarray | None = None,
        iterations: int = 200,
        tolerance: float = 1e-6,
    ) -> np.ndarray:
        """Damped least-squares IK with a null-space pull to mid-range (for set-ups, not 1 kHz)."""
        q = self.q_middle.copy() if q_start is None else np.array(q_start, dtype=float)
        target = pin.SE3(np.asarray(rotation, dtype=float), np.asarray(position, dtype=float))
        for _ in range(iterations):
            current_p, current_r = self.tcp_pose(q)
            err = np.concatenate(
                [target.translation - current_p, pin.log3(target.rotation @ current_r.T)]
            )
            if np.linalg.norm(err) < tolerance:
                break
            pin.computeJointJacobians(self.model, self.data, q)
            jac = pin.getFrameJacobian(self.model, self.data, self.tcp_frame_id, self._frame)
            jjt = jac @ jac.T + 1e-4 * self._eye6
            step = jac.T @ np.linalg.solve(jjt, err)
            null = np.eye(self.n_joints) - jac.T @ np.linalg.solve(jjt, jac)
            q = q + step + 0.05 * null @ (self.q_middle - q)
            q = np.clip(q, self.q_lower, self.q_upper)
        return q
