"""Cartesian impedance control of the probe (paper, "Robot Interaction Control").

    τ = Jᵀ F + (I − Jᵀ Λ J M⁻¹) τ₀ + C(q, q̇) q̇ + g(q),   F = K x̃ + D ẋ̃

x̃ stacks the position error and the SO(3) orientation error log(R_ref Rᵀ) (an axis-angle
vector in the base frame: no Euler angles, no singularity short of π). D comes from double
diagonalisation of K and Λ(q) with damping factor ξ, so every closed-loop mode of
Λ x̃̈ + D x̃̇ + K x̃ = W_ext is damped with ξ. τ₀ is a joint impedance toward the middle of the
joint ranges (the paper's secondary task); the dynamically consistent projector keeps it
from producing any TCP acceleration.

Force limit: each of x, y, z of the commanded translational force is clipped to 10 N, as
KUKA's `setMaxControlForce` limits the control force per Cartesian axis. We clip in the
robot base frame by default because that is the frame of F_ee in FollowerState, of the
operator's force feedback and of the ≤ 10 N per-axis safety requirement, so the bound holds
by construction where it is checked; `force_limit_frame="tool"` clips in the TCP frame
instead (KUKA's own choice: the impedance frame), which bounds the pressing force along the
probe axis. The spring force K x̃ is clipped first, then the damping D ẋ̃ is added and
the sum clipped again: so the bound holds for the whole command (transients included),
and damping still acts while the spring is saturated: while the probe moves into the skin
the damper lowers the command below the limit instead of being clipped away, which would
let a saturated press overshoot (measured: 11.8 N quasi-static with one clip of the sum
for a 20 mm step into the skin). Joint torques are finally clipped to the URDF limits.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.linalg import lapack

from services.follower.control.impedance_kernel import impedance_law
from services.follower.control.robot_model import RobotDynamics, RobotModel


@dataclass(frozen=True)
class ImpedanceParameters:
    """Defaults are the paper's (Experiments section) unless marked."""

    translational_stiffness: float = 1000.0
    """N/m, each of x, y, z."""
    rotational_stiffness: float = 30.0
    """N·m/rad, about each axis."""
    damping_ratio: float = 1.0
    """ξ of the double diagonalisation."""
    max_force_per_axis: float = 10.0
    """N, each translational component of F."""
    force_limit_frame: Literal["base", "tool"] = "base"
    nullspace_stiffness: float = 10.0
    """N·m/rad toward mid-range (ours: slow self-motion, ~0.5 Hz on the elbow)."""
    nullspace_damping: float = 2.0
    """N·m·s/rad (ours: small enough for explicit 1 kHz stepping of the light wrist)."""
    torque_limit_scale: float = 1.0
    """Fraction of the URDF effort limits the controller may command."""


@dataclass(slots=True)
class ControlOutput:
    torque: np.ndarray
    wrench_command: np.ndarray
    """F = [force; moment] at the TCP, base frame, after the force limit."""
    pose_error: np.ndarray
    """x̃ = [p_ref − p; log(R_ref Rᵀ)], base frame."""
    force_limited: bool
    torque_limited: bool


def double_diagonalisation_damping(
    stiffness: np.ndarray, dynamics: RobotDynamics, damping_ratio: float
) -> np.ndarray:
    """D = 2ξ B √A Bᵀ with Λ = B Bᵀ and A = B⁻¹ K B⁻ᵀ (Albu-Schäffer et al., 2003).

    In the coordinates y = Vᵀ Bᵀ x̃ (A = V W Vᵀ) the closed loop decouples into
    ÿᵢ + 2ξ√wᵢ ẏᵢ + wᵢ yᵢ = 0: the natural frequencies √wᵢ are the generalised eigenvalues
    of (K, Λ).
    """
    chol = dynamics.task_inertia_inv_chol  # B⁻¹ = Lᵀ
    a = chol.T @ (stiffness[:, None] * chol)
    w, v, info = lapack.dsyev(a)
    if info != 0:
        raise np.linalg.LinAlgError("eigen-decomposition of B⁻¹ K B⁻ᵀ failed")
    bv = dynamics.task_inertia_sqrt @ v
    return (2.0 * damping_ratio) * (bv * np.sqrt(np.maximum(w, 0.0))) @ bv.T


def modal_frequencies(stiffness: np.ndarray, dynamics: RobotDynamics) -> np.ndarray:
    """Undamped closed-loop natural frequencies (rad/s) at this configuration."""
    chol = dynamics.task_inertia_inv_chol
    w = np.linalg.eigvalsh(chol.T @ (stiffness[:, None] * chol))
    return np.sqrt(np.maximum(w, 0.0))


class CartesianImpedanceController:
    """The paper's control law over a `RobotDynamics` snapshot; stateless per cycle."""

    def __init__(
        self,
        tau_limit: np.ndarray,
        nullspace_target: np.ndarray,
        parameters: ImpedanceParameters | None = None,
    ) -> None:
        self.parameters = parameters or ImpedanceParameters()
        p = self.parameters
        self.stiffness = np.array([p.translational_stiffness] * 3 + [p.rotational_stiffness] * 3)
        self.tau_limit = p.torque_limit_scale * np.asarray(tau_limit, float)
        self.nullspace_target = np.asarray(nullspace_target, float).copy()
        self._two_xi_sqrt_stiffness = 2.0 * p.damping_ratio * np.sqrt(self.stiffness)
        self._kn = float(p.nullspace_stiffness)
        self._dn = float(p.nullspace_damping)
        self._kn_target = self._kn * self.nullspace_target
        self._max_force = float(p.max_force_per_axis)
        self._tool_frame = p.force_limit_frame == "tool"
        self._zero_twist = np.zeros(6)
        self._warm_up()

    def set_nullspace_target(self, q_target: np.ndarray) -> None:
        self.nullspace_target = np.asarray(q_target, float).copy()
        self._kn_target = self._kn * self.nullspace_target

    @classmethod
    def for_model(
        cls, model: RobotModel, parameters: ImpedanceParameters | None = None
    ) -> CartesianImpedanceController:
        """Torque limits and mid-range null-space target from a `RobotModel`."""
        return cls(model.tau_limit, model.q_middle, parameters)

    def compute(
        self,
        dynamics: RobotDynamics,
        reference_position: np.ndarray,
        reference_rotation: np.ndarray,
        reference_twist: np.ndarray | None = None,
    ) -> ControlOutput:
        """Joint torques for one cycle. `reference_twist` (base frame, [v; ω]) defaults to 0.

        The law runs in one compiled kernel (`impedance_kernel.impedance_law`, ~10 µs; as
        numpy calls it cost ~70 µs of call overhead): D is never formed, D ẋ̃ is applied as
        2ξ (B V √W)(B V)ᵀ ẋ̃, and Jᵀ is applied once to F − Λ J M⁻¹ τ₀.
        The null-space target is read at construction (`set_nullspace_target` to change).
        """
        n = self.tau_limit.shape[0]
        torque, wrench, error = np.empty(n), np.empty(6), np.empty(6)
        force_limited, torque_limited = impedance_law(
            np.ascontiguousarray(reference_position, dtype=float),
            np.ascontiguousarray(reference_rotation, dtype=float),
            self._zero_twist
            if reference_twist is None
            else np.ascontiguousarray(reference_twist, dtype=float),
            dynamics.tcp_position,
            dynamics.tcp_rotation,
            dynamics.tcp_twist,
            dynamics.task_inertia_inv_chol,
            dynamics.task_inertia_sqrt,
            dynamics.jacobian_bar_t,
            dynamics.jacobian,
            dynamics.q,
            dynamics.dq,
            dynamics.nonlinear_effects,
            self.stiffness,
            self._two_xi_sqrt_stiffness,
            self._kn_target,
            self.tau_limit,
            self._kn,
            self._dn,
            self._max_force,
            self._tool_frame,
            torque,
            wrench,
            error,
        )
        return ControlOutput(torque, wrench, error, force_limited, torque_limited)

    def _warm_up(self) -> None:
        """One call on a made-up state, so the kernel is compiled (or loaded from numba's
        cache) before the 1 kHz loop and not in its first cycle."""
        n = self.tau_limit.shape[0]
        eye6, zeros6 = np.eye(6), np.zeros(6)
        jacobian = np.ascontiguousarray(np.eye(6, n))
        dynamics = RobotDynamics(
            q=self.nullspace_target.copy(),
            dq=np.zeros(n),
            mass_matrix=np.eye(n),
            mass_matrix_inv_chol=np.eye(n),
            nonlinear_effects=np.zeros(n),
            jacobian=jacobian,
            tcp_position=zeros6[:3].copy(),
            tcp_rotation=np.eye(3),
            tcp_twist=zeros6.copy(),
            task_inertia=eye6.copy(),
            task_inertia_sqrt=eye6.copy(),
            task_inertia_inv_chol=eye6.copy(),
            jacobian_bar_t=jacobian.copy(),
        )
        self.compute(dynamics, np.zeros(3), np.eye(3))
