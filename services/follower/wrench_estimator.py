"""External wrench at the TCP from joint torques: a generalised-momentum observer.

    r(t) = K_O ( p(t) − p(0) − ∫₀ᵗ (τ + Ṁ q̇ − C q̇ − g + r) ds ),   p = M q̇

(De Luca & Mattone, 2003, written with Ṁ q̇ − (C q̇ + g) = Cᵀ q̇ − g). r is a first-order
low-pass (bandwidth K_O) of the external joint torque τ_ext, with no acceleration and no
inversion of M. Ṁ q̇ comes from the difference of M between cycles, so one cycle costs a few
matrix-vector products on top of what the controller already computed. The TCP wrench is
W = J̄ᵀ τ_ext = Λ J M⁻¹ τ_ext, the dynamically consistent inverse of τ_ext = Jᵀ W.
"""

from __future__ import annotations

import numpy as np

from services.follower.robot_model import RobotDynamics


class MomentumObserver:
    """Estimates τ_ext and the TCP wrench (base frame, [f; m], applied *on* the robot)."""

    def __init__(self, n_joints: int, gain: float = 100.0, period_s: float = 0.001) -> None:
        self.gain = gain
        """K_O in 1/s: 100 gives a 10 ms time constant, well below the 50 ms force window."""
        self.period_s = period_s
        self._rate = 1.0 / period_s
        self.external_torque = np.zeros(n_joints)
        self._integral = np.zeros(n_joints)
        self._p0: np.ndarray | None = None
        self._mass_prev: np.ndarray | None = None
        self._drive_prev: np.ndarray | None = None

    def reset(self) -> None:
        self.external_torque[:] = 0.0
        self._integral[:] = 0.0
        self._p0 = None
        self._mass_prev = None
        self._drive_prev = None

    def update(self, dynamics: RobotDynamics, applied_torque: np.ndarray) -> np.ndarray:
        """Advance one period; `applied_torque` is what acts over the coming period.

        Returns τ_ext (N·m per joint). Call once per cycle, before or after the controller
        (only `applied_torque` must be the torque the robot actually receives).
        """
        mass = dynamics.mass_matrix
        momentum = np.dot(mass, dynamics.dq)
        if self._p0 is None:
            self._p0 = momentum
            self._mass_prev = mass
        else:
            # trapezoid-free explicit step: the drive of the previous period
            self._integral += self.period_s * (self._drive_prev + self.external_torque)
            self.external_torque = self.gain * (momentum - self._p0 - self._integral)
        # Ṁ q̇ ≈ (M_k − M_{k−1}) q̇_k / T
        mass_rate_dq = (momentum - np.dot(self._mass_prev, dynamics.dq)) * self._rate
        self._drive_prev = applied_torque + mass_rate_dq - dynamics.nonlinear_effects
        self._mass_prev = mass
        return self.external_torque

    def tcp_wrench(self, dynamics: RobotDynamics) -> np.ndarray:
        """External wrench at the TCP, base frame: Λ J M⁻¹ τ_ext."""
        return np.dot(dynamics.jacobian_bar_t, self.external_torque)
