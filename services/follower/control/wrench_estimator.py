"""External wrench at the TCP from joint torques: a generalised-momentum observer.

    r(t) = K_O ( p(t) − p(0) − ∫₀ᵗ (τ + Ṁ q̇ − C q̇ − g + r) ds ),   p = M q̇

(De Luca & Mattone, 2003, written with Ṁ q̇ − (C q̇ + g) = Cᵀ q̇ − g). r is a first-order
low-pass (bandwidth K_O) of the external joint torque τ_ext, with no acceleration and no
inversion of M. Ṁ q̇ comes from the difference of M between cycles, so one cycle costs a few
matrix-vector products on top of what the controller already computed (one compiled
kernel, `impedance_kernel.momentum_observer_step`). The TCP wrench is
W = J̄ᵀ τ_ext = Λ J M⁻¹ τ_ext, the dynamically consistent inverse of τ_ext = Jᵀ W.
"""

from __future__ import annotations

import numpy as np

from services.follower.control.impedance_kernel import momentum_observer_step
from services.follower.control.robot_model import RobotDynamics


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
        self._wrench: np.ndarray | None = None
        self._wrench_dynamics: RobotDynamics | None = None
        """The kernel computes the TCP wrench with τ_ext; `tcp_wrench` hands it out once."""
        self._warm_up(n_joints)

    @staticmethod
    def _warm_up(n: int) -> None:
        """Compile (or load from numba's cache) the step kernel before the 1 kHz loop."""
        eye, zeros = np.eye(n), np.zeros(n)
        momentum_observer_step(
            eye, eye, zeros, zeros, zeros, zeros, zeros.copy(), zeros, zeros, 1e-3, 1.0, 1e3,
            np.zeros((6, n)), np.empty(n), np.empty(n), np.empty(6),
        )  # fmt: skip

    def reset(self) -> None:
        self.external_torque[:] = 0.0
        self._integral[:] = 0.0
        self._p0 = None
        self._mass_prev = None
        self._drive_prev = None
        self._wrench_dynamics = None

    def update(self, dynamics: RobotDynamics, applied_torque: np.ndarray) -> np.ndarray:
        """Advance one period; `applied_torque` is what acts over the coming period.

        Returns τ_ext (N·m per joint). Call once per cycle, before or after the controller
        (only `applied_torque` must be the torque the robot actually receives).
        """
        mass = dynamics.mass_matrix
        self._wrench_dynamics = None
        if self._p0 is None:
            self._p0 = np.dot(mass, dynamics.dq)
            self._mass_prev = mass
            # Ṁ q̇ is 0 on the first period: no previous M
            self._drive_prev = applied_torque - dynamics.nonlinear_effects
            return self.external_torque
        n = self._integral.shape[0]
        external, drive, wrench = np.empty(n), np.empty(n), np.empty(6)
        # trapezoid-free explicit step: the drive of the previous period
        momentum_observer_step(
            mass,
            self._mass_prev,
            dynamics.dq,
            dynamics.nonlinear_effects,
            np.ascontiguousarray(applied_torque, dtype=float),
            self._p0,
            self._integral,
            self._drive_prev,
            self.external_torque,
            float(self.period_s),
            float(self.gain),
            float(self._rate),
            dynamics.jacobian_bar_t,
            external,
            drive,
            wrench,
        )
        self.external_torque, self._drive_prev, self._mass_prev = external, drive, mass
        self._wrench, self._wrench_dynamics = wrench, dynamics
        return self.external_torque

    def tcp_wrench(self, dynamics: RobotDynamics) -> np.ndarray:
        """External wrench at the TCP, base frame: Λ J M⁻¹ τ_ext."""
        if dynamics is self._wrench_dynamics:  # computed by `update` with this τ_ext
            self._wrench_dynamics = None
            return self._wrench  # type: ignore[return-value]
        return np.dot(dynamics.jacobian_bar_t, self.external_torque)
