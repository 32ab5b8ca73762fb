"""The simulated arm a follower drives: the MuJoCo iiwa + probe facing a patient's skin.

The follower site runs it; the camera site renders the same scene from its tripods.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass
class SimulatedArm:
    """What `build_simulated_arm` puts together: the robot, its model and the skin."""

    robot: Any
    model: Any
    scene: Any
    q0: np.ndarray = field(default_factory=lambda: np.zeros(7))


def load_skin(path: Path) -> Any:
    """The ground-truth skin for the scene: an `anatomy synth` folder (or its
    ground_truth/anatomy.npz), or any triangle mesh file open3d reads (.ply, .obj, .stl),
    in the robot base frame. The height field covers the torso facing the robot."""
    from services.anatomy.synthetic.subject_folder import ground_truth_folder
    from services.follower.simulation.patient_surface import heightfield_from_mesh

    path = Path(path)
    if path.is_dir():
        path = ground_truth_folder(path) / "anatomy.npz"
    if path.suffix == ".npz":
        with np.load(path) as data:
            vertices, faces = data["skin_vertices"], data["skin_faces"]
    else:
        import open3d as o3d

        mesh = o3d.io.read_triangle_mesh(str(path))
        vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.triangles)
    if len(faces) == 0:
        raise ValueError(f"{path}: no triangles")
    vertices = np.asarray(vertices, float)
    faces = np.asarray(faces)
    # The torso: within 25 cm of the mid-sagittal plane, 70 cm tall around the chest.
    centroids = vertices[faces].mean(axis=1)
    near_midline = np.abs(centroids[:, 1] - np.median(vertices[:, 1])) < 0.25
    chest_z = np.median(centroids[near_midline, 2]) if near_midline.any() else 0.0
    torso = near_midline & (np.abs(centroids[:, 2] - chest_z) < 0.35)
    if not torso.any():
        raise ValueError(f"{path}: no torso in front of the robot")
    used, compact = np.unique(faces[torso], return_inverse=True)
    return heightfield_from_mesh(vertices[used], compact.reshape(-1, 3))


def build_simulated_arm(skin: Any = None) -> SimulatedArm:
    """MuJoCo iiwa + probe in front of `skin` (a HeightField; default: the analytic chest),
    started at the home pose 10 cm in front of the chest."""
    from services.follower.control.robot_model import RobotModel
    from services.follower.core.workspace import (
        HOME_JOINT_GUESS,
        HOME_POSITION,
        PROBE_FACING_PATIENT,
    )
    from services.follower.simulation.mujoco_scene import build_scene
    from services.follower.simulation.sim_robot import SimRobot

    model = RobotModel()
    q0 = model.inverse_kinematics(HOME_POSITION, PROBE_FACING_PATIENT, HOME_JOINT_GUESS)
    scene = build_scene(skin)
    return SimulatedArm(robot=SimRobot(scene, q0=q0), model=model, scene=scene, q0=q0)
