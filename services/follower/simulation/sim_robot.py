"""The MuJoCo robot behind `RobotInterface`: 1 kHz physics, one step per control cycle."""

from __future__ import annotations

import mujoco
import numpy as np

from services.follower.control.impedance_kernel import flange_wrench_at_tcp
from services.follower.core.robot_interface import RobotState
from services.follower.simulation.mujoco_scene import MujocoScene, build_scene


class SimRobot:
    """iiwa + probe + patient in MuJoCo. Implements `RobotInterface`.

    Extra, simulation-only views (ground truth, never available on a real arm): the
    contact force of the skin on the probe, the skin indentation and the TCP pose.
    """

    def __init__(self, scene: MujocoScene | None = None, q0: np.ndarray | None = None) -> None:
        self.scene = scene or build_scene()
        self.model = self.scene.model
        self.data = mujoco.MjData(self.model)
        self.n_joints = len(self.scene.joint_dof)
        self.control_period_s = float(self.model.opt.timestep)
        self._qpos = _as_slice(self.scene.joint_qpos)
        self._dof = _as_slice(self.scene.joint_dof)
        self._tool_mass = float(self.model.body_subtreemass[self.scene.tool_body])
        self._gravity = np.array(self.model.opt.gravity)
        self._skin_geom = self.model.geom("skin").id
        self._force = np.zeros(6)
        self.reset(q0)
        self._bind_views()

    def _bind_views(self) -> None:
        """MjData attribute access builds a numpy view each time (~1 µs): bind them once."""
        d, s = self.data, self.scene
        self._q_view = d.qpos[self._qpos]
        self._dq_view = d.qvel[self._dof]
        self._tau_view = d.actuator_force
        self._ctrl_view = d.ctrl
        self._flange_rot = d.site_xmat[s.flange_site]
        self._flange_pos = d.site_xpos[s.flange_site]
        self._tcp_pos = d.site_xpos[s.tcp_site]
        self._tool_com = d.subtree_com[s.tool_body]
        self._sensors = d.sensordata
        self._force_adr = int(s.force_sensor_adr)
        self._torque_adr = int(s.torque_sensor_adr)
        self._weight = self._tool_mass * self._gravity
        self.flange_wrench_at_tcp()  # warm-up: compile/load the kernel with these views' types

    def reset(self, q: np.ndarray | None = None, dq: np.ndarray | None = None) -> None:
        mujoco.mj_resetData(self.model, self.data)
        if q is not None:
            self.data.qpos[self._qpos] = q
        if dq is not None:
            self.data.qvel[self._dof] = dq
        mujoco.mj_forward(self.model, self.data)

    # RobotInterface -------------------------------------------------------------------
    def read_state(self) -> RobotState:
        return RobotState(
            time_s=float(self.data.time),
            q=self._q_view.copy(),
            dq=self._dq_view.copy(),
            tau=self._tau_view.copy(),
            wrench=self.flange_wrench_at_tcp(),
        )

    def command_torque(self, tau: np.ndarray) -> None:
        self._ctrl_view[:] = tau  # the actuators clip to the URDF effort limits

    def step(self) -> None:
        mujoco.mj_step(self.model, self.data)

    # simulation views -----------------------------------------------------------------
    @property
    def tool_mass_kg(self) -> float:
        """Mass of the tool (probe and flange adapter: the tool body's subtree), kg."""
        return self._tool_mass

    def flange_wrench_at_tcp(self) -> np.ndarray:
        """External wrench on the tool at the TCP (base frame) from the flange F/T sensor.

        The sensor reads what the flange exerts on the tool (site frame). Quasi-static
        balance of the tool (mass m, centre c) gives the external wrench at the TCP:
        f = −f_s − m g,  m_tcp = −t_s − (p_s − p_tcp) × f_s − (c − p_tcp) × m g.
        The tool's own acceleration is neglected (0.39 kg: < 0.1 N at 0.25 m/s²).
        Compiled (`impedance_kernel.flange_wrench_at_tcp`): ~1 µs instead of ~5 in floats.
        """
        out = np.empty(6)
        flange_wrench_at_tcp(
            self._sensors,
            self._force_adr,
            self._torque_adr,
            self._flange_rot,
            self._flange_pos,
            self._tcp_pos,
            self._tool_com,
            self._weight,
            out,
        )
        return out

    def skin_contact_force(self) -> np.ndarray:
        """Total force of the skin on the robot (base frame, N): the ground truth."""
        d, m = self.data, self.model
        total = np.zeros(3)
        for i in range(d.ncon):
            contact = d.contact[i]
            if contact.geom1 != self._skin_geom and contact.geom2 != self._skin_geom:
                continue
            mujoco.mj_contactForce(m, d, i, self._force)
            # contact frame rows: normal (geom1 → geom2), then tangents; force on geom2
            force = contact.frame.reshape(3, 3).T @ self._force[:3]
            total += force if contact.geom2 != self._skin_geom else -force
        return total

    def skin_indentation(self) -> float:
        return self.scene.skin_indentation(self.data)

    def tcp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        return self.scene.tcp_pose(self.data)

    def skin_distance(self) -> float:
        """Height of the TCP above the (undeformed) skin along the patch normal."""
        return self.scene.skin.distance(self.data.site_xpos[self.scene.tcp_site])


def _as_slice(indices: np.ndarray) -> slice:
    """Contiguous indices as a slice, so that indexing gives a view, not a copy."""
    indices = np.asarray(indices)
    start = int(indices[0])
    if not np.array_equal(indices, np.arange(start, start + len(indices))):
        raise ValueError("the arm's joints must be contiguous in qpos/qvel")
    return slice(start, start + len(indices))
