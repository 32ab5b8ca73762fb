"""A flat ribbed phantom facing the robot, its scene and probe poses on it.

Phantom (services/ultrasound/phantom.py, defaults): skin plane x = 0.95 m, four horizontal
ribs 30 mm apart at heights 0.355, 0.385, 0.415, 0.445 m (so intercostal spaces centre at
0.37, 0.40, 0.43 m), rib 7 mm thick and 12 mm tall, 15 mm of soft tissue over the ribs. The
pleura then lies 15 + 7 + 1.5 = 23.5 mm under the skin.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from services.geometry import so3

SKIN_X = 0.95
INTERCOSTAL_Z = 0.40
RIB_Z = 0.415
PLEURA_REST_DEPTH = 0.0235
RIB_TOP_REST_DEPTH = 0.015
NORMAL_TO_SKIN = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
"""TCP axes (columns) of a probe normal to the phantom: z = +x (into the body), x = +y
(along the ribs), y = +z (up)."""


def tilted(axis: str, degrees: float) -> np.ndarray:
    """NORMAL_TO_SKIN turned about its own TCP axis ('x': out of plane, 'y': in plane,
    'z': about the probe axis)."""
    angle = np.radians(degrees) * np.eye(3)["xyz".index(axis)]
    return NORMAL_TO_SKIN @ so3.to_matrix_array(so3.exp(angle))


def pressing(force_n: float = 3.0, rotation: np.ndarray = NORMAL_TO_SKIN) -> np.ndarray:
    """The external wrench of a skin pushing back on a probe pressing with `force_n`."""
    return np.concatenate([-force_n * rotation[:, 2], np.zeros(3)])


@pytest.fixture(scope="session")
def poses() -> SimpleNamespace:
    """The constants and pose helpers above, for the tests (conftest is not importable)."""
    return SimpleNamespace(
        skin_x=SKIN_X,
        intercostal_z=INTERCOSTAL_Z,
        rib_z=RIB_Z,
        pleura_rest_depth=PLEURA_REST_DEPTH,
        rib_top_rest_depth=RIB_TOP_REST_DEPTH,
        normal=NORMAL_TO_SKIN,
        quat=so3.from_matrix_array,
        tilted=tilted,
        pressing=pressing,
    )


@pytest.fixture(scope="session")
def phantom():
    from services.ultrasound.phantom import flat_phantom

    return flat_phantom()


@pytest.fixture(scope="session")
def scene(phantom):
    from services.ultrasound.ground_truth_scene import scene_from_ribs

    return scene_from_ribs(phantom.skin, phantom.ribs, phantom.curves, name="phantom")


@pytest.fixture
def simulator(scene):
    from services.ultrasound.simulator import UltrasoundSimulator

    return UltrasoundSimulator(scene, seed=7)


@pytest.fixture
def frame_at(simulator):
    """frame_at(z, indentation_m, rotation, force_n): a frame at phantom height z."""

    def make(
        z: float = INTERCOSTAL_Z,
        indentation_m: float = 0.002,
        rotation: np.ndarray = NORMAL_TO_SKIN,
        force_n: float = 3.0,
        y: float = 0.0,
    ):
        position = np.array([SKIN_X + indentation_m, y, z])
        wrench = pressing(force_n, rotation) if force_n else np.zeros(6)
        return simulator.frame(position, so3.from_matrix_array(rotation), wrench)

    return make
