"""The checks every reference passes before it reaches the controller.

Run twice: on each decoded LeaderCommand (in the safety gate) and again on what the
reference filter (virtual fixtures) hands to the controller, so nothing a filter produces
can bypass them. Order: finite → unit quaternion → workspace clamp → hard jump bound
(reject) → per-cycle step limit (approach at the limit).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

from services.follower.core.workspace import WorkspaceBox
from services.geometry.so3 import Quat, angle_between, normalise, step_toward

Vector3 = tuple[float, float, float]


@dataclass(frozen=True)
class ReferenceLimits:
    workspace: WorkspaceBox = field(default_factory=WorkspaceBox)
    max_step_m: float = 0.0005
    """Per cycle (0.5 m/s at 1 kHz, faster than a hand moves a probe): larger steps are
    approached at this rate."""
    max_rotation_step_rad: float = 0.005
    """Per cycle (5 rad/s)."""
    hard_jump_m: float = 0.05
    """A reference further than this from the last safe one is rejected, not approached."""
    hard_jump_rad: float = 0.8
    quaternion_norm_tolerance: float = 0.05
    """|‖q‖ − 1| beyond this is a corrupt quaternion, not rounding: rejected."""


class ReferenceCheck(NamedTuple):
    ok: bool
    position: Vector3
    orientation: Quat
    """The reference to use: the validated one, or the previous one when rejected."""
    reason: str | None = None
    """Why it was rejected (`non_finite`, `quaternion_norm`, `jump`)."""
    clamped: bool = False
    rate_limited: bool = False


def validate_reference(
    position: Sequence[float],
    orientation: Sequence[float],
    previous_position: Sequence[float],
    previous_orientation: Sequence[float],
    limits: ReferenceLimits,
    step_limit: bool = True,
) -> ReferenceCheck:
    """Validate one reference pose (base frame, quaternion w, x, y, z) against the last
    safe one. Pure: no state, no clock. Plain float arithmetic (runs 2–3× per cycle)."""
    prev_p = (float(previous_position[0]), float(previous_position[1]), float(previous_position[2]))
    prev_q = (
        float(previous_orientation[0]),
        float(previous_orientation[1]),
        float(previous_orientation[2]),
        float(previous_orientation[3]),
    )
    try:
        if len(position) != 3 or len(orientation) != 4:
            return ReferenceCheck(False, prev_p, prev_q, "malformed")
        px, py, pz = float(position[0]), float(position[1]), float(position[2])
        qw, qx, qy, qz = (
            float(orientation[0]),
            float(orientation[1]),
            float(orientation[2]),
            float(orientation[3]),
        )
    except (TypeError, ValueError):
        return ReferenceCheck(False, prev_p, prev_q, "malformed")
    # a NaN or inf anywhere makes the sum non-finite
    if not math.isfinite(px + py + pz + qw + qx + qy + qz) or not math.isfinite(
        px * px + py * py + pz * pz
    ):
        return ReferenceCheck(False, prev_p, prev_q, "non_finite")
    norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    if not math.isfinite(norm) or abs(norm - 1.0) > limits.quaternion_norm_tolerance:
        return ReferenceCheck(False, prev_p, prev_q, "quaternion_norm")
    quat = (qw / norm, qx / norm, qy / norm, qz / norm)
    (lx, ly, lz), (ux, uy, uz) = limits.workspace.lower, limits.workspace.upper
    cx = lx if px < lx else ux if px > ux else px
    cy = ly if py < ly else uy if py > uy else py
    cz = lz if pz < lz else uz if pz > uz else pz
    clamped = cx != px or cy != py or cz != pz
    return bound_step((cx, cy, cz), quat, prev_p, prev_q, limits, step_limit, clamped)


def bound_step(
    position: Vector3,
    orientation: Quat,
    previous_position: Vector3,
    previous_orientation: Quat,
    limits: ReferenceLimits,
    step_limit: bool = True,
    clamped: bool = False,
) -> ReferenceCheck:
    """The last two checks alone, for a reference already known finite, unit and inside
    the box: reject beyond the hard jump bound, else approach at the per-cycle step."""
    cx, cy, cz = position
    px, py, pz = previous_position
    dx, dy, dz = cx - px, cy - py, cz - pz
    distance = math.sqrt(dx * dx + dy * dy + dz * dz)
    if distance > limits.hard_jump_m or (
        angle_between(orientation, previous_orientation) > limits.hard_jump_rad
    ):
        return ReferenceCheck(False, previous_position, previous_orientation, "jump", clamped)
    if not step_limit:
        return ReferenceCheck(True, position, orientation, None, clamped)
    limited = distance > limits.max_step_m
    if limited:
        k = limits.max_step_m / distance
        cx, cy, cz = px + k * dx, py + k * dy, pz + k * dz
    quat, rot_limited = step_toward(previous_orientation, orientation, limits.max_rotation_step_rad)
    return ReferenceCheck(True, (cx, cy, cz), quat, None, clamped, limited or rot_limited)


class ReferenceValidator:
    """`validate_reference` with memory of the last safe reference and counted reasons:
    the controller-input stage (after the reference filter)."""

    def __init__(
        self,
        position: Sequence[float],
        orientation: Sequence[float],
        limits: ReferenceLimits | None = None,
    ) -> None:
        self.limits = limits or ReferenceLimits()
        self.position: Vector3 = tuple(float(v) for v in position)  # type: ignore[assignment]
        self.orientation: Quat = normalise(orientation)
        self.rejections: Counter[str] = Counter()
        self.clamped = 0
        self.rate_limited = 0

    def reset(self, position: Sequence[float], orientation: Sequence[float]) -> None:
        self.position = tuple(float(v) for v in position)  # type: ignore[assignment]
        self.orientation = normalise(orientation)

    def __call__(self, position: Sequence[float], orientation: Sequence[float]) -> ReferenceCheck:
        check = validate_reference(
            position, orientation, self.position, self.orientation, self.limits
        )
        if check.reason is not None:
            self.rejections[check.reason] += 1
        self.clamped += check.clamped
        self.rate_limited += check.rate_limited
        self.position, self.orientation = check.position, check.orientation
        return check
