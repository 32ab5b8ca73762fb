"""Shared fixtures of the follower tests: one robot model, the home pose, a probe pose just
in front of the default chest, and a fresh simulated robot per test."""

from __future__ import annotations

import numpy as np
import pytest

from services.follower.control.robot_model import RobotModel
from services.follower.core.workspace import HOME_JOINT_GUESS, HOME_POSITION, PROBE_FACING_PATIENT
from services.follower.simulation.mujoco_scene import build_scene
from services.follower.simulation.patient_surface import default_chest_surface
from services.follower.simulation.sim_robot import SimRobot

SKIN = default_chest_surface()
CHEST_POINT = (0.0, 0.0)
"""Patch (x, y) of the contact tests: the sternum, where the surface is symmetric about the
probe face (the capsule touches at the TCP) and the skin normal is −x, along the lumped
tissue spring."""
PROBE_LONGITUDINAL = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
"""Probe into the chest (tool z = +x) with the array along the body axis (tool x = +z): the
face spans the sternal groove lengthwise."""


@pytest.fixture(scope="session")
def model() -> RobotModel:
    return RobotModel()


@pytest.fixture(scope="session")
def q_home(model: RobotModel) -> np.ndarray:
    return model.inverse_kinematics(HOME_POSITION, PROBE_FACING_PATIENT, HOME_JOINT_GUESS)


def skin_point() -> np.ndarray:
    return SKIN.surface_point(*CHEST_POINT)


@pytest.fixture(scope="session")
def q_touch(model: RobotModel, q_home: np.ndarray) -> np.ndarray:
    """TCP 2 mm in front of the skin at CHEST_POINT, probe along −normal (+x)."""
    target = skin_point() + 0.002 * SKIN.outward_normal
    return model.inverse_kinematics(target, PROBE_LONGITUDINAL, q_home)


@pytest.fixture(scope="session")
def scene():
    return build_scene(SKIN)


@pytest.fixture
def sim(scene) -> SimRobot:
    return SimRobot(scene)
