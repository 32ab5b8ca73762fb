"""Offscreen views of the follower's MuJoCo scene with the arm at a given joint vector.

The scene comes from the follower's own builder and skin, so the views show the same robot
and patient as the simulation; only the kinematics are run (no physics: the joints are the
follower's measured ones). On a machine without a GPU MuJoCo renders through OSMesa
(MUJOCO_GL=osmesa, set by the camera process before MuJoCo loads).
"""

from __future__ import annotations

import mujoco
import numpy as np

from services.cameras.viewpoints import TripodView


class SceneRenderer:
    def __init__(self, model: mujoco.MjModel, joint_qpos: np.ndarray, width: int, height: int):
        self.model = model
        self.data = mujoco.MjData(model)
        self.joint_qpos = np.asarray(joint_qpos)
        self.width, self.height = width, height
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        self._renderer: mujoco.Renderer | None = mujoco.Renderer(model, height, width)
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE

    @property
    def fovy_deg(self) -> float:
        return float(self.model.vis.global_.fovy)

    def set_joints(self, q: np.ndarray) -> None:
        self.data.qpos[self.joint_qpos] = q
        mujoco.mj_kinematics(self.model, self.data)

    def render(self, view: TripodView) -> np.ndarray:
        """H × W × 3 uint8."""
        assert self._renderer is not None, "renderer closed"
        camera = self._camera
        camera.lookat[:] = view.lookat
        camera.distance = view.distance
        camera.azimuth = view.azimuth_deg
        camera.elevation = view.elevation_deg
        self._renderer.update_scene(self.data, camera)
        return self._renderer.render()

    def close(self) -> None:
        """Free the GL context now (a context left to the garbage collector can crash)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
