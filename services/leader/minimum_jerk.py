"""Minimum-jerk reaching moves: how people move a hand-held tool from one pose to another.

The path is straight and the speed bell-shaped, s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ with τ = t / T
(Flash & Hogan 1985): zero velocity and acceleration at both ends. The orientation follows the
same s along the slerp arc, so position and orientation arrive together.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from services.geometry import so3

PEAK_TO_MEAN_SPEED = 1.875
"""ṡ peaks at τ = 1/2 with 15/8 of the mean speed."""


def time_scaling(tau: float) -> float:
    tau = min(1.0, max(0.0, tau))
    return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))


def time_scaling_rate(tau: float) -> float:
    """ds/dτ."""
    if tau <= 0.0 or tau >= 1.0:
        return 0.0
    return 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau)


def move_duration(
    distance_m: float,
    angle_rad: float,
    mean_speed_m_s: float,
    mean_angular_speed_rad_s: float,
    minimum_s: float = 0.3,
) -> float:
    """The time a move takes at the given mean speeds (the slower of the two parts)."""
    return max(minimum_s, distance_m / mean_speed_m_s, angle_rad / mean_angular_speed_rad_s)


class MinimumJerkMove:
    """A move from (p0, q0) to (p1, q1) starting at t0_s and lasting duration_s."""

    def __init__(
        self,
        start_position: Sequence[float],
        start_orientation: Sequence[float],
        end_position: Sequence[float],
        end_orientation: Sequence[float],
        t0_s: float,
        duration_s: float,
    ) -> None:
        if not duration_s > 0.0:
            raise ValueError("a move needs a positive duration")
        self.p0 = np.asarray(start_position, dtype=float).copy()
        self.p1 = np.asarray(end_position, dtype=float).copy()
        self.q0 = so3.unit(start_orientation)
        self.q1 = so3.unit(end_orientation)
        self._axis_angle = np.array(so3.log(so3.compose(self.q1, so3.inverse(self.q0))))
        self.t0_s = float(t0_s)
        self.duration_s = float(duration_s)

    def _tau(self, t_s: float) -> float:
        return (t_s - self.t0_s) / self.duration_s

    def pose(self, t_s: float) -> tuple[np.ndarray, so3.Quat]:
        s = time_scaling(self._tau(t_s))
        position = self.p0 + s * (self.p1 - self.p0)
        orientation = so3.compose(so3.exp(s * self._axis_angle), self.q0)
        return position, so3.unit(orientation)

    def velocity(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Linear (m/s) and angular (rad/s, spatial) velocity."""
        rate = time_scaling_rate(self._tau(t_s)) / self.duration_s
        return rate * (self.p1 - self.p0), rate * self._axis_angle

    def finished(self, t_s: float) -> bool:
        return t_s >= self.t0_s + self.duration_s

    @property
    def angle_rad(self) -> float:
        return float(math.sqrt(self._axis_angle @ self._axis_angle))
