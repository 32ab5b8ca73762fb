"""A toy follower for closed-loop tests of leader devices: no physics engine, no network.

The robot tracks the reference with a first-order lag (its impedance loop's bandwidth); the
skin is a spring wall at a plane through the true exam point. Contact force, in series with the
robot's 1000 N/m: F = k_eff · penetration of the reference, k_eff = 1 / (1/K_robot + 1/k_skin).
The image is valid when the probe sits in the intercostal window around the true point
(|offset across the ribs| < window) and its tilt about the probe's y is small; elsewhere the
rib's shadow covers most of the line. Optional delay lines on both directions.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from services.geometry import so3


@dataclass
class ToyFollower:
    point: np.ndarray
    inward_normal: np.ndarray
    rib_direction: np.ndarray
    tcp_position: np.ndarray
    tcp_orientation: np.ndarray
    robot_stiffness: float = 1000.0
    skin_stiffness: float = 800.0
    tracking_time_constant_s: float = 0.02
    window_m: float = 0.006
    tilt_offset_rad: float = 0.0
    """The tilt the image shows at the ideal orientation (a tilted pleura)."""
    delay_steps: int = 0
    dt: float = 0.001
    force_n: float = 0.0
    _free: np.ndarray = field(init=False)
    _to_robot: deque = field(init=False)
    _to_leader: deque = field(init=False)

    def __post_init__(self) -> None:
        self.inward_normal = self.inward_normal / np.linalg.norm(self.inward_normal)
        self._free = self.tcp_position.copy()
        self._to_robot = deque()
        self._to_leader = deque()

    @property
    def across_ribs(self) -> np.ndarray:
        return np.cross(self.inward_normal, self.rib_direction)

    def step(self, position, orientation) -> SimpleNamespace:
        """One control cycle with the leader's latest reference; returns the state the
        leader sees (delayed when delay_steps > 0)."""
        self._to_robot.append((np.asarray(position, float), so3.unit(orientation)))
        while len(self._to_robot) > self.delay_steps + 1:
            self._to_robot.popleft()
        ref_p, ref_q = self._to_robot[0]
        alpha = 1.0 - math.exp(-self.dt / self.tracking_time_constant_s)
        self._free = self._free + alpha * (ref_p - self._free)
        depth = float((self._free - self.point) @ self.inward_normal)
        k_eff = 1.0 / (1.0 / self.robot_stiffness + 1.0 / self.skin_stiffness)
        self.force_n = k_eff * max(0.0, depth)
        self.tcp_position = self._free - (self.force_n / self.robot_stiffness) * self.inward_normal
        self.tcp_orientation = ref_q
        wrench = tuple(float(v) for v in (-self.force_n * self.inward_normal)) + (0.0,) * 3
        state = SimpleNamespace(
            tcp_position=tuple(self.tcp_position),
            tcp_orientation=tuple(self.tcp_orientation),
            wrench=wrench,
        )
        self._to_leader.append(state)
        while len(self._to_leader) > self.delay_steps + 1:
            self._to_leader.popleft()
        return self._to_leader[0]

    def tilt_rad(self) -> float:
        """The pleural line's tilt in the image: the probe's rotation about its y away from
        the skin normal, plus the pleura's own tilt."""
        m = so3.to_matrix_array(self.tcp_orientation)
        z, y = m[:, 2], m[:, 1]
        n = self.inward_normal - (self.inward_normal @ y) * y
        return float(math.atan2(np.cross(n, z) @ y, z @ n)) + self.tilt_offset_rad

    def ultrasound(self) -> SimpleNamespace:
        in_contact = self.force_n > 0.2
        offset = float((self.tcp_position - self.point) @ self.across_ribs)
        visible = 0.95 if abs(offset) < self.window_m else 0.2
        tilt = self.tilt_rad()
        valid = in_contact and visible >= 0.8 and abs(tilt) < 0.05
        return SimpleNamespace(
            in_contact=in_contact,
            pleura_visible_fraction=visible if in_contact else 0.0,
            pleura_tilt_rad=tilt,
            valid=valid,
            offset=offset,
        )
