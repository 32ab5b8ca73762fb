"""The study's reach check: IK on the follower's robot model finds what the probe can touch."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from services.follower.control.robot_model import RobotModel
from services.study.reachability import exam_point_reach, out_of_reach
from services.study.report_text import reach_lines


def test_a_pose_the_arm_holds_is_reached_and_one_far_beyond_it_is_not(tmp_path: Path) -> None:
    robot = RobotModel()
    q = robot.q_middle.copy()
    q[1], q[3] = 0.6, -1.2  # a bent arm, the probe somewhere in front of the robot
    position, rotation = robot.tcp_pose(q)
    near = {"position": position, "normal": rotation[:, 2]}
    far = {"position": np.array([1.6, 0.0, 0.4]), "normal": np.array([1.0, 0.0, 0.0])}
    folder = tmp_path / "ground_truth"
    folder.mkdir()
    np.savez(
        folder / "anatomy.npz",
        exam_right_ics2_mcl_position=near["position"],
        exam_right_ics2_mcl_inward_normal=near["normal"],
        exam_left_ics2_mcl_position=far["position"],
        exam_left_ics2_mcl_inward_normal=far["normal"],
    )
    reach = exam_point_reach(tmp_path, robot)
    assert set(reach) == {"right_ics2_mcl", "left_ics2_mcl"}
    assert reach["right_ics2_mcl"] < 1.0
    assert reach["left_ics2_mcl"] > 200.0  # 1.6 m from the base: beyond the arm and probe
    assert out_of_reach(reach) == ["left_ics2_mcl"]
    text = " ".join(reach_lines({"p1": reach}, ["left_ics2_mcl"]))
    assert "p1 left_ics2_mcl" in text and "right_ics2_mcl" not in text
    assert "within the robot's reach" in reach_lines({"p1": reach}, ["right_ics2_mcl"])[0]
