"""Can the robot put the probe on each of a patient's exam points?

A synthetic patient stands where its spec places it (chest 0.93–1.00 m from the robot base,
feet on the floor), and some bodies put an exam point beyond the iiwa's reach with the probe
along the skin's inward normal. A trial there fails in both conditions, for the set-up's
sake and not the operator's. The study measures it before any trial and reports it beside
the results, so such a pair is read for what it is.

Reach is judged by damped least-squares IK on the follower's own robot model, at the pose
the exam asks for: probe z along the inward normal, probe x along the ribs (toward the
patient's left, as the operator holds it). Several starting poses are tried, and the
smallest TCP position miss is kept.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from services.exam.points import EXAM_POINTS
from services.geometry import so3
from services.leader.operator_belief import PATIENT_LEFT

REACH_TOLERANCE_MM = 5.0
"""A point is out of reach when the best pose found misses it by more than this: about the
tissue's indentation at the exam's contact force, within which the probe still touches."""


def exam_frame(inward_normal: np.ndarray) -> np.ndarray:
    """Probe axes in the base frame: z along the normal, x along the ribs (patient's left)."""
    frame = so3.frame_matrix(np.asarray(inward_normal, float).tolist(), PATIENT_LEFT)
    if frame is None:
        raise ValueError(f"no exam frame about {inward_normal}: along the ribs")
    return np.reshape(frame, (3, 3))


def reach_miss_mm(
    robot, position: np.ndarray, inward_normal: np.ndarray, starts: int = 12
) -> float:
    """Smallest TCP miss (mm) over IK starts, the probe at the exam's orientation."""
    rng = np.random.default_rng(0)
    rotation = exam_frame(inward_normal)
    best = np.inf
    for k in range(starts):
        q_start = None if k == 0 else rng.uniform(robot.q_lower, robot.q_upper)
        q = robot.inverse_kinematics(position, rotation, q_start, 400)
        best = min(best, float(np.linalg.norm(robot.tcp_pose(q)[0] - position)) * 1e3)
        if best < 0.1:
            break
    return best


def exam_point_reach(subject_dir: Path, robot=None) -> dict[str, float]:
    """name -> reach miss (mm) of each true exam point of the patient in `subject_dir`."""
    if robot is None:
        from services.follower.control.robot_model import RobotModel

        robot = RobotModel()
    folder = subject_dir / "ground_truth"
    if not folder.is_dir():
        folder = subject_dir
    with np.load(folder / "anatomy.npz") as truth:
        return {
            name: round(
                reach_miss_mm(
                    robot, truth[f"exam_{name}_position"], truth[f"exam_{name}_inward_normal"]
                ),
                1,
            )
            for name in EXAM_POINTS
            if f"exam_{name}_position" in truth.files
        }


def out_of_reach(reach: dict[str, float]) -> list[str]:
    return [name for name, miss in reach.items() if miss > REACH_TOLERANCE_MM]
