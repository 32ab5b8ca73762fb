"""Where the simulated patient and the room are, in the robot base frame.

Convention (robot base frame, metres): origin at the robot base, z up; the robot base stands on
a pedestal 1.0 m above the floor, so the floor is the plane z = −1.0. The patient stands in
T-pose facing the robot: the anterior chest surface (at nipple level) is at x ≈ 0.95 (where
the iiwa reaches all four exam points with the probe normal to the skin and joint margin; the
follower's workspace and home pose assume it), the
patient's anterior direction is −x (toward the robot), the patient's left is −y and right +y,
the mid-sagittal plane is y ≈ 0. A wall stands behind the patient at x = 1.75; the two
tripod cameras stand in front of the patient, left and right of the robot.
"""

from __future__ import annotations

FLOOR_Z_M = -1.0
CHEST_X_M = 0.95
WALL_X_M = 1.75
CAMERA_DISTANCE_M = 1.75
CAMERA_AZIMUTH_DEG = 40.0
"""Each camera sits this far off the patient's anterior axis, one on each side."""
CAMERA_HEIGHT_ABOVE_FLOOR_M = 1.55

PATIENT_WORKSPACE = {
    "x": (0.55, 1.65),
    "y": (-1.25, 1.25),
    "z": (FLOOR_Z_M + 0.03, FLOOR_Z_M + 2.3),
}
"""Crop box of the geometric segmenter: where a patient can stand in front of the robot."""
