"""Objective validity of one frame, from the same imaged geometry as the picture.

The paper's criterion, made measurable: the pleural line is visible over at least 80 % of the
image width and horizontal. A line shows the pleura when it couples, its pleura lies within the
image, no rib shadows it and the pleura's echo is at least half its normal-incidence value
(past about 20° off normal the specular echo has faded). Visible fraction = such lines over
all lines. Tilt = angle of the least-squares line through the visible pleura's image depths
against the image's lateral axis (positive: deeper toward +x); ±10° counts as horizontal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from services.ultrasound.imaged_lines import ImagedLines


@dataclass(frozen=True)
class ValidityRule:
    min_visible_fraction: float = 0.8
    max_tilt_rad: float = math.radians(10.0)
    min_pleura_echo: float = 0.5
    hold_s: float = 2.0
    """How long valid frames must last for a valid acquisition (acquisition_hold.py)."""
    max_frame_gap_s: float = 0.25
    """A hold is broken when frames stop for longer than this."""


@dataclass(frozen=True)
class FrameValidity:
    in_contact: bool
    visible_fraction: float
    tilt_rad: float
    """0.0 when fewer than two lines show the pleura (the frame is invalid then)."""
    valid: bool
    reason: str
    """Why not valid ("" when valid): "no contact", "pleura visible 42 % < 80 %", ..."""


def pleura_seen(lines: ImagedLines, depth_m: float, rule: ValidityRule) -> np.ndarray:
    return lines.coupled & (lines.pleura_echo >= rule.min_pleura_echo) & (lines.pleura_m <= depth_m)


def pleura_tilt(lateral_m: np.ndarray, depth_m: np.ndarray) -> float:
    """Angle (rad) of the least-squares line depth(lateral); 0 with fewer than 2 points."""
    if len(lateral_m) < 2:
        return 0.0
    x = lateral_m - lateral_m.mean()
    sxx = float(x @ x)
    if sxx <= 0.0:
        return 0.0
    return math.atan(float(x @ (depth_m - depth_m.mean())) / sxx)


def assess_frame(
    lines: ImagedLines, depth_m: float, rule: ValidityRule | None = None
) -> FrameValidity:
    rule = rule or ValidityRule()
    if not lines.in_contact:
        return FrameValidity(False, 0.0, 0.0, False, "no contact")
    seen = pleura_seen(lines, depth_m, rule)
    fraction = float(seen.mean())
    tilt = pleura_tilt(lines.lateral_m[seen], lines.pleura_m[seen])
    if fraction < rule.min_visible_fraction:
        reason = f"pleura visible {fraction:.0%} < {rule.min_visible_fraction:.0%}"
    elif abs(tilt) > rule.max_tilt_rad:
        reason = (
            f"pleura tilted {math.degrees(tilt):.1f}° (> ±{math.degrees(rule.max_tilt_rad):.0f}°)"
        )
    else:
        reason = ""
    return FrameValidity(True, fraction, tilt, reason == "", reason)
