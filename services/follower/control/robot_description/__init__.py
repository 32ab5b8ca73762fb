"""Robot description of the follower: LBR iiwa 14 R820 with the ultrasound probe tool.

The URDF is generated once by `generate_urdf.py` and committed; Pinocchio (control model)
and MuJoCo (simulation) both load this one file.
"""

from __future__ import annotations

from pathlib import Path

URDF_PATH: Path = Path(__file__).with_name("iiwa14_probe.urdf")
JOINT_NAMES: tuple[str, ...] = tuple(f"joint_a{i}" for i in range(1, 8))
FLANGE_FRAME = "flange"
PROBE_BODY = "probe_adapter"
"""First body of the tool: the flange force/torque sensor measures what passes into it."""
TCP_FRAME = "tcp"
FACE_COLLISION = "transducer_face"


def urdf_path() -> Path:
    """Path of the committed URDF (package data)."""
    return URDF_PATH


def urdf_text() -> str:
    return URDF_PATH.read_text()
