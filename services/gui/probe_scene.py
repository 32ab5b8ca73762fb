"""The probe and the fixtures from FollowerState and VFStatus: measured probe, reference
ghost, constrained pose, the measured force arrow, the fixtures' correction arrow (from the
operator's reference to where the fixtures let the probe go: the violated constraint, drawn
while it is over a millimetre) and the orientation cones that are active.

A cone of axis i (x red, y green, z blue) is drawn at the constrained probe about the ideal
frame's axis i with the fixture's half-angle θ_i, only while that cone's constraint is active,
as in the paper: the probe's axis i must stay inside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from schemas import FollowerState, VFStatus
from services.geometry import so3
from services.gui import colours

CONE_HALF_ANGLE_RAD = 0.4
"""θ1 = θ2 = θ3 of the paper."""
CONE_LENGTH_M = 0.06
FORCE_SCALE_M_PER_N = 0.01
"""1 cm of arrow per newton: 10 N, the force limit, is a 10 cm arrow."""


@dataclass(frozen=True)
class Pose:
    position: tuple[float, float, float]
    wxyz: tuple[float, float, float, float]


@dataclass(frozen=True)
class ProbeNodes:
    measured: Pose
    reference: Pose
    constrained: Pose
    force_from: tuple[float, float, float]
    force_to: tuple[float, float, float]
    force_n: float
    correction_from: tuple[float, float, float] = (0.0, 0.0, 0.0)
    correction_to: tuple[float, float, float] = (0.0, 0.0, 0.0)
    correction_mm: float = 0.0


CORRECTION_SHOWN_MM = 1.0
"""The correction arrow appears once the fixtures move the reference by more than this."""


@dataclass(frozen=True)
class ConeNode:
    name: str
    axis_index: int
    vertices: np.ndarray
    faces: np.ndarray
    colour: tuple[int, int, int]


DISPLAY_DECIMALS = 4
"""Poses rounded to 0.1 mm and 1e-4 (quaternion): a still probe then sends nothing."""


def _r(values) -> tuple[float, ...]:
    return tuple(round(float(v), DISPLAY_DECIMALS) for v in values)


def _pose(position, wxyz) -> Pose:
    return Pose(_r(position), _r(wxyz))  # type: ignore[arg-type]


def probe_nodes(state: FollowerState) -> ProbeNodes:
    force = np.asarray(state.wrench[:3], float)
    start = np.asarray(state.tcp_position, float)
    end = start + FORCE_SCALE_M_PER_N * force
    reference = np.asarray(state.reference_position, float)
    constrained = np.asarray(state.constrained_position, float)
    return ProbeNodes(
        measured=_pose(state.tcp_position, state.tcp_orientation),
        reference=_pose(state.reference_position, state.reference_orientation),
        constrained=_pose(state.constrained_position, state.constrained_orientation),
        force_from=_r(start),  # type: ignore[arg-type]
        force_to=_r(end),  # type: ignore[arg-type]
        force_n=round(float(np.linalg.norm(force)), 2),
        correction_from=_r(reference),  # type: ignore[arg-type]
        correction_to=_r(constrained),  # type: ignore[arg-type]
        correction_mm=round(1e3 * float(np.linalg.norm(constrained - reference)), 1),
    )


def cone_mesh(
    apex: np.ndarray, axis: np.ndarray, half_angle: float, length: float, segments: int = 24
) -> tuple[np.ndarray, np.ndarray]:
    """An open cone (apex + rim ring) around unit `axis`, as vertices and faces."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    radius = length * math.tan(half_angle)
    angles = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
    rim = (
        np.asarray(apex, float)
        + length * axis
        + radius * (np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * v)
    )
    vertices = np.vstack([apex, rim]).astype(np.float32)
    faces = np.array([[0, 1 + i, 1 + (i + 1) % segments] for i in range(segments)], np.int32)
    return vertices, faces


def active_cones(
    state: FollowerState, vf: VFStatus | None, half_angle: float = CONE_HALF_ANGLE_RAD
) -> list[ConeNode]:
    """One cone per active orientation constraint; none while VF is off or inactive. Each
    opens about the ideal frame's axis (the region the probe's axis must stay in), from the
    constrained probe; about the probe's own axis when the status names no ideal frame."""
    if vf is None or not vf.enabled or not vf.orientation_active:
        return []
    frame = vf.ideal_orientation or state.constrained_orientation
    rotation = so3.to_matrix_array(frame)
    apex = np.asarray(state.constrained_position, float)
    cones = []
    for i in sorted(set(vf.active_cones)):
        if i not in (0, 1, 2):
            continue
        vertices, faces = cone_mesh(apex, rotation[:, i], half_angle, CONE_LENGTH_M)
        cones.append(
            ConeNode(f"/fixtures/cone_{'xyz'[i]}", i, vertices, faces, colours.CONE_AXES[i])
        )
    return cones
