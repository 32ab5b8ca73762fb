"""The operator's hand holding the device: a mass-spring-damper in 6 DoF.

The hand's intent (where the operator means the stylus to be) pulls it through the hand's own
stiffness and damping; the wrench the device renders pushes it:

    m a = k (x_intent − x) − b v + f          (translation, isotropic)
    I α = k_r log(q_intent q⁻¹) − b_r ω + τ   (rotation, spatial, isotropic)

so a constant rendered force f displaces the hand by f / k from its intent, which is what lets
force feedback and the cues act on a simulated operator as they act on a person. Integrated with
semi-implicit Euler (velocity first, then pose), in sub-steps short enough for stability.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from services.geometry import so3

MAX_STEP_S = 0.1
"""A longer gap (a stalled caller) is integrated as this long: the hand cannot catch up."""


@dataclass(frozen=True)
class HandImpedance:
    mass_kg: float = 1.0
    stiffness_n_per_m: float = 300.0
    damping_ns_per_m: float = 24.0
    inertia_kgm2: float = 0.004
    rot_stiffness_nm_per_rad: float = 2.0
    rot_damping_nms_per_rad: float = 0.12

    def __post_init__(self) -> None:
        values = (self.mass_kg, self.stiffness_n_per_m, self.inertia_kgm2)
        if min(values) <= 0 or min(self.damping_ns_per_m, self.rot_damping_nms_per_rad) < 0:
            raise ValueError("hand mass, inertia and stiffness must be positive, damping >= 0")
        if self.rot_stiffness_nm_per_rad <= 0:
            raise ValueError("the hand's rotational stiffness must be positive")

    def stable_step_s(self) -> float:
        """A sub-step well inside semi-implicit Euler's stability region (ω dt < 2, b dt/m
        < 2) for both translation and rotation."""
        w_t = math.sqrt(self.stiffness_n_per_m / self.mass_kg)
        w_r = math.sqrt(self.rot_stiffness_nm_per_rad / self.inertia_kgm2)
        d_t = self.damping_ns_per_m / self.mass_kg
        d_r = self.rot_damping_nms_per_rad / self.inertia_kgm2
        return 0.2 / max(w_t, w_r, d_t, d_r)

    def displacement(self, frequency_hz: float) -> float:
        """|x / f| of the free hand at this frequency (metres per newton)."""
        w = 2.0 * math.pi * frequency_hz
        return 1.0 / abs(complex(self.stiffness_n_per_m - self.mass_kg * w * w,
                                 self.damping_ns_per_m * w))  # fmt: skip


class HandModel:
    """Pose, velocities, and `step` under an intent and a wrench (device frame)."""

    def __init__(
        self,
        impedance: HandImpedance,
        position: Sequence[float] = (0.0, 0.0, 0.0),
        orientation: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
    ) -> None:
        self.impedance = impedance
        self._max_dt = min(impedance.stable_step_s(), 0.001)
        self.reset(position, orientation)

    def reset(self, position: Sequence[float], orientation: Sequence[float]) -> None:
        self.position = np.asarray(position, dtype=float).copy()
        self.orientation = so3.unit(orientation)
        self.velocity = np.zeros(3)
        self.angular_velocity = np.zeros(3)

    def step(
        self,
        intent_position: Sequence[float],
        intent_orientation: Sequence[float],
        wrench: Sequence[float],
        dt: float,
    ) -> None:
        """Advance dt seconds with the intent and the wrench [f; τ] held constant."""
        dt = min(max(0.0, dt), MAX_STEP_S)
        if dt <= 0.0:
            return
        imp = self.impedance
        tx, ty, tz = (float(v) for v in intent_position)
        target_q = so3.unit(intent_orientation)
        fx, fy, fz, mx, my, mz = (float(v) for v in wrench[:6])
        n = max(1, math.ceil(dt / self._max_dt - 1e-9))
        h = dt / n
        k, b, g = imp.stiffness_n_per_m, imp.damping_ns_per_m, h / imp.mass_kg
        k_r, b_r, g_r = (
            imp.rot_stiffness_nm_per_rad,
            imp.rot_damping_nms_per_rad,
            h / imp.inertia_kgm2,
        )
        px, py, pz = self.position.tolist()
        vx, vy, vz = self.velocity.tolist()
        wx, wy, wz = self.angular_velocity.tolist()
        q = self.orientation
        for _ in range(n):
            vx += g * (k * (tx - px) - b * vx + fx)
            vy += g * (k * (ty - py) - b * vy + fy)
            vz += g * (k * (tz - pz) - b * vz + fz)
            px, py, pz = px + h * vx, py + h * vy, pz + h * vz
            ex, ey, ez = so3.error_rotvec(target_q, q)
            wx += g_r * (k_r * ex - b_r * wx + mx)
            wy += g_r * (k_r * ey - b_r * wy + my)
            wz += g_r * (k_r * ez - b_r * wz + mz)
            q = so3.unit(so3.compose(so3.exp((h * wx, h * wy, h * wz)), q))
        self.position = np.array([px, py, pz])
        self.velocity = np.array([vx, vy, vz])
        self.orientation = q
        self.angular_velocity = np.array([wx, wy, wz])
