"""Device pose ↔ robot reference: scaling, a fixed view rotation, clutch and indexing.

Motion is mapped relative to an index pair (a device pose and the robot pose it stands for):

    p_robot = p_robot0 + s · R (p_dev − p_dev0)
    q_robot = (r ⊗ q_dev ⊗ q_dev0⁻¹ ⊗ r⁻¹) ⊗ q_robot0

where r (R) is the fixed rotation from the operator's view (the device frame) to the robot base
frame (the patient's frame, the robot standing in front of the patient) and s the position
scale. Rotations are not scaled: a scaled rotation would make the probe's axis disagree with
the stylus the operator holds. Indexing (`index`) sets the pair, so engaging never asks the
robot to jump; the clutch is continuous re-indexing: while clutched the robot reference stays
where it was and the device moves freely, so on release the motion resumes from there.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from services.geometry import so3


class WorkspaceMapping:
    """Scale, view rotation and the index pair; `to_robot` keeps the last output for the
    clutch. One per device."""

    def __init__(
        self,
        scale: float = 1.0,
        view_rotation: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
        force_scale: float = 1.0,
        torque_scale: float = 1.0,
    ) -> None:
        """`scale`: robot metres per device metre; `view_rotation`: device (operator's view)
        frame → robot base frame, (w, x, y, z); `force_scale`, `torque_scale`: device units
        per robot unit of the rendered wrench (after the renderer's own gains)."""
        if not scale > 0.0:
            raise ValueError("the position scale must be positive")
        self.scale = float(scale)
        self.force_scale = float(force_scale)
        self.torque_scale = float(torque_scale)
        self._r = so3.unit(view_rotation)
        # Not indexed yet: the device's origin stands for the robot's, axes through r.
        self._dev_p, self._dev_q = np.zeros(3), so3.IDENTITY
        self._rob_p, self._rob_q = np.zeros(3), so3.IDENTITY
        self._update_constant()
        self._last: tuple[np.ndarray, so3.Quat] | None = None
        self.indexed = False

    def index(
        self,
        robot_position: Sequence[float],
        robot_orientation: Sequence[float],
        device_position: Sequence[float],
        device_orientation: Sequence[float],
    ) -> None:
        """From now on this device pose stands for this robot pose."""
        self._rob_p = np.asarray(robot_position, dtype=float).copy()
        self._rob_q = so3.unit(robot_orientation)
        self._dev_p = np.asarray(device_position, dtype=float).copy()
        self._dev_q = so3.unit(device_orientation)
        self._last = (self._rob_p.copy(), self._rob_q)
        self._update_constant()
        self.indexed = True

    def _update_constant(self) -> None:
        # q_robot = r ⊗ q_dev ⊗ c with c = q_dev0⁻¹ ⊗ r⁻¹ ⊗ q_robot0
        self._c = so3.compose(
            so3.compose(so3.inverse(self._dev_q), so3.inverse(self._r)), self._rob_q
        )

    def to_robot(
        self,
        device_position: Sequence[float],
        device_orientation: Sequence[float],
        clutched: bool = False,
    ) -> tuple[np.ndarray, so3.Quat]:
        """The robot reference for a device pose; while clutched the last one, held."""
        if clutched and self._last is not None:
            self.index(*self._last, device_position, device_orientation)
            return self._last[0].copy(), self._last[1]
        d = self._dev_p
        dp = (device_position[0] - d[0], device_position[1] - d[1], device_position[2] - d[2])
        x, y, z = so3.rotate(self._r, dp)
        s = self.scale
        r = self._rob_p
        position = np.array([r[0] + s * x, r[1] + s * y, r[2] + s * z])
        q = so3.compose(so3.compose(self._r, so3.unit(device_orientation)), self._c)
        orientation = so3.unit(q)
        self._last = (position, orientation)
        return position.copy(), orientation

    def to_device(
        self, robot_position: Sequence[float], robot_orientation: Sequence[float]
    ) -> tuple[np.ndarray, so3.Quat]:
        """The device pose that maps to this robot pose (the inverse of `to_robot`)."""
        r = self._rob_p
        dp = (robot_position[0] - r[0], robot_position[1] - r[1], robot_position[2] - r[2])
        x, y, z = so3.rotate(so3.inverse(self._r), dp)
        k = 1.0 / self.scale
        d = self._dev_p
        position = np.array([d[0] + k * x, d[1] + k * y, d[2] + k * z])
        rq = so3.unit(robot_orientation)
        q = so3.compose(so3.compose(so3.inverse(self._r), rq), so3.inverse(self._c))
        return position, so3.unit(q)

    def wrench_to_device(self, wrench: Sequence[float]) -> np.ndarray:
        """A base-frame wrench [f; τ] in the device frame, scaled for the device."""
        back = so3.inverse(self._r)
        fx, fy, fz = so3.rotate(back, (wrench[0], wrench[1], wrench[2]))
        tx, ty, tz = so3.rotate(back, (wrench[3], wrench[4], wrench[5]))
        f, t = self.force_scale, self.torque_scale
        return np.array([f * fx, f * fy, f * fz, t * tx, t * ty, t * tz])

    def vector_to_device(self, vector: Sequence[float]) -> np.ndarray:
        """A base-frame direction in the device frame (no scaling)."""
        return np.array(so3.rotate(so3.inverse(self._r), vector))
