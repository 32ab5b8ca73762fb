"""What the operator does with the ultrasound image while holding the probe on a point.

- valid image: stay still (the exam's rule wants it held 2 s);
- shadowed (the pleural line visible over less than the needed fraction: a rib's shadow over
  part or all of the image): slide across the ribs (the probe's y, cranio-caudal) in a sine of
  growing amplitude around the best place seen so far; after `search_patience_s` without a
  valid image, go back to the best place and turn the probe about its axis once through
  ±`rotate_amplitude_rad` (an image plane that crosses the intercostal space at an angle is
  half shadowed wherever it slides), keep the best turn, and slide again;
- tilted (enough of the line visible but not horizontal, or half of it and clearly tilted, by
  `tilt_noticed_rad` or more): rock about the probe's y (the normal of the image
  plane) against the tilt. The operator does not know the image's sign convention: every
  `reaction_s` it compares the mean tilt with the previous stretch's and turns the other way
  when it grew (the sign found is kept for later points);
- no contact: nothing here (pressing is `PressToForce`'s job).

A bad image must persist for `reaction_s` before the operator acts on it, except that a slide
or turn stops as soon as the line shows (that is what the operator is looking for). Offsets
and angles move at most at the manoeuvres' own peak speeds, so no change of plan jumps.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from services.leader.operator_profile import OperatorProfile

Mode = Literal["hold", "sweep", "rotate", "tilt"]
Judgement = Literal["good", "no_contact", "shadowed", "tilted"]
FRAME_STALE_S = 0.5
"""An image older than this is no longer looked at (no image: nothing to act on)."""
SEARCH_REGION = 2.0
"""Slides stay within this many sweep amplitudes of the believed point (about one
intercostal space): the best place seen moves the sweep's centre, within this region."""
WORSE_BY_RAD = 0.01
PARTLY_VISIBLE = 0.5
"""Growth of the mean tilt between stretches that counts as 'getting worse'."""


def judge(frame: Any, visible_fraction_needed: float, tilt_noticed_rad: float) -> Judgement:
    """The operator's reading of a frame (schemas.UltrasoundFrame or alike). A line seen over
    enough of the width but invalid is tilted; a partly shadowed line is levelled first only
    when at least half of what is needed shows and it is clearly tilted (the slope of a small
    piece says little: it follows whichever piece shows)."""
    if bool(frame.valid):
        return "good"
    if not bool(frame.in_contact):
        return "no_contact"
    visible = float(frame.pleura_visible_fraction)
    if visible >= visible_fraction_needed:
        return "tilted"
    clearly_tilted = abs(float(frame.pleura_tilt_rad)) >= tilt_noticed_rad
    if visible >= PARTLY_VISIBLE * visible_fraction_needed and clearly_tilted:
        return "tilted"
    return "shadowed"


def _towards(value: float, target: float, max_step: float) -> float:
    return value + max(-max_step, min(max_step, target - value))


class ImageSearch:
    """Feed frames with `observe`; `step` gives, relative to the believed pose, the slide
    (m, along the probe's y), the rock (rad, about the probe's y) and the turn (rad, about
    the probe's z)."""

    def __init__(self, profile: OperatorProfile, tilt_sign: float = 1.0) -> None:
        self.profile = profile
        self.tilt_sign = tilt_sign
        self.mode: Mode = "hold"
        self.offset_m = 0.0
        self.angle_rad = 0.0
        self.turn_rad = 0.0
        self._frame: Any = None
        self._frame_t = -math.inf
        self._bad: Judgement | None = None
        self._bad_since = 0.0
        self._best = (-1.0, 0.0, 0.0)
        """(visible fraction, offset, turn) of the best frame seen while searching."""
        self._phase_t0 = 0.0
        self._phase = 0.0
        self._centre = 0.0
        self._tilts: list[float] = []
        self._previous_mean_tilt: float | None = None
        self._stretch_t0 = 0.0

    # -- inputs -----------------------------------------------------------------------------
    def observe(self, frame: Any, t_s: float) -> None:
        if self.mode in ("sweep", "rotate") and bool(frame.in_contact):
            visible = float(frame.pleura_visible_fraction)
            if visible > self._best[0]:
                self._best = (visible, self.offset_m, self.turn_rad)
        if self.mode == "tilt" and bool(frame.in_contact):
            self._tilts.append(abs(float(frame.pleura_tilt_rad)))
        self._frame, self._frame_t = frame, t_s

    # -- output -----------------------------------------------------------------------------
    def step(self, t_s: float, dt: float) -> tuple[float, float, float]:
        judgement: Judgement = "good"
        if self._frame is not None and t_s - self._frame_t <= FRAME_STALE_S:
            p = self.profile
            judgement = judge(self._frame, p.visible_fraction_needed, p.tilt_noticed_rad)
        self._decide(judgement, t_s)
        if self.mode == "sweep":
            self._sweep(t_s, dt)
        elif self.mode == "rotate":
            self._rotate(t_s, dt)
        elif self.mode == "tilt" and self._frame is not None:
            self._rock(t_s, dt)
        return self.offset_m, self.angle_rad, self.turn_rad

    # -- decisions --------------------------------------------------------------------------
    def _decide(self, judgement: Judgement, t_s: float) -> None:
        if judgement in ("good", "no_contact"):
            self._bad = None
            self.mode = "hold"
            return
        if judgement != self._bad:
            self._bad, self._bad_since = judgement, t_s
        searching = self.mode in ("sweep", "rotate")
        found_line = searching and judgement == "tilted"
        if t_s - self._bad_since < self.profile.reaction_s and not found_line:
            return
        if judgement == "tilted":
            if self.mode != "tilt":
                self._start_rocking(t_s)
        elif not searching:
            self._start_sweep(t_s)

    def _start_sweep(self, t_s: float) -> None:
        self.mode = "sweep"
        self._phase_t0, self._phase = t_s, 0.0
        self._centre = self._best[1] if self._best[0] >= 0.0 else self.offset_m

    def _start_rotating(self, t_s: float) -> None:
        self.mode = "rotate"
        self._phase_t0, self._phase = t_s, 0.0
        self._centre = self._best[2]

    def _start_rocking(self, t_s: float) -> None:
        self.mode = "tilt"
        self._tilts = []
        self._previous_mean_tilt = None
        self._stretch_t0 = t_s

    # -- manoeuvres -------------------------------------------------------------------------
    def _sweep(self, t_s: float, dt: float) -> None:
        p = self.profile
        if t_s - self._phase_t0 >= p.search_patience_s:
            self._start_rotating(t_s)
            return
        self._phase += 2.0 * math.pi * dt / p.sweep_period_s
        growth = min(1.0, self._phase / (2.0 * math.pi * max(1, p.sweep_cycles)))
        amplitude = p.sweep_amplitude_min_m + growth * (
            p.sweep_amplitude_max_m - p.sweep_amplitude_min_m
        )
        limit = SEARCH_REGION * p.sweep_amplitude_max_m
        centre = max(-limit, min(limit, self._centre))
        desired = max(-limit, min(limit, centre + amplitude * math.sin(self._phase)))
        speed = 2.0 * math.pi * p.sweep_amplitude_max_m / p.sweep_period_s
        self.offset_m = _towards(self.offset_m, desired, speed * dt)
        self.turn_rad = _towards(self.turn_rad, self._best[2], self._turn_speed() * dt)

    def _turn_speed(self) -> float:
        p = self.profile
        return 2.0 * math.pi * p.rotate_amplitude_rad / p.rotate_period_s

    def _rotate(self, t_s: float, dt: float) -> None:
        p = self.profile
        if t_s - self._phase_t0 >= p.rotate_period_s:
            self._start_sweep(t_s)
            return
        self._phase += 2.0 * math.pi * dt / p.rotate_period_s
        desired = self._centre + p.rotate_amplitude_rad * math.sin(self._phase)
        self.turn_rad = _towards(self.turn_rad, desired, self._turn_speed() * dt)
        speed = 2.0 * math.pi * p.sweep_amplitude_max_m / p.sweep_period_s
        self.offset_m = _towards(self.offset_m, self._best[1], speed * dt)

    def _rock(self, t_s: float, dt: float) -> None:
        p = self.profile
        if t_s - self._stretch_t0 >= p.reaction_s and self._tilts:
            mean = sum(self._tilts) / len(self._tilts)
            previous = self._previous_mean_tilt
            if previous is not None and mean > previous + WORSE_BY_RAD:
                self.tilt_sign = -self.tilt_sign
            self._previous_mean_tilt = mean
            self._tilts = []
            self._stretch_t0 = t_s
        tilt = float(self._frame.pleura_tilt_rad)
        self.angle_rad -= self.tilt_sign * p.tilt_rate_per_s * tilt * dt
        limit = p.max_tilt_correction_rad
        self.angle_rad = max(-limit, min(limit, self.angle_rad))
