"""What the operator does with the ultrasound image while holding the probe on a point.

- valid image: stay still (the exam's rule wants it held 2 s);
- shadowed (the pleural line visible over less than the needed fraction: a rib's shadow):
  sweep across the ribs (the probe's y, cranio-caudal) around the point, in a sine of growing
  amplitude; after `search_patience_s` without a valid image, go back to where the line was
  best seen and start again from there;
- tilted (enough line visible but not horizontal): rotate about the probe's y (the normal of the
  image plane) against the tilt; the operator does not know the image's sign convention in
  advance, so when the tilt grows it turns the other way (and keeps that for later points);
- no contact: nothing here (pressing is `PressToForce`'s job).

A bad image must persist for `reaction_s` before the operator acts on it, except that a sweep
stops as soon as the line shows (that is what the operator is looking for). The sweep's offset
moves at most at the sweep's own peak speed, so re-centring never jumps.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from services.leader.operator_profile import OperatorProfile

Mode = Literal["hold", "sweep", "tilt"]
Judgement = Literal["good", "no_contact", "shadowed", "tilted"]
FRAME_STALE_S = 0.5
"""An image older than this is no longer looked at (no image: nothing to act on)."""
WORSE_BY_RAD = 0.002
"""Tilt growth between frames that counts as 'getting worse' (above frame-to-frame noise)."""


def judge(frame: Any, visible_fraction_needed: float) -> Judgement:
    """The operator's reading of a frame (schemas.UltrasoundFrame or alike)."""
    if bool(frame.valid):
        return "good"
    if not bool(frame.in_contact):
        return "no_contact"
    if float(frame.pleura_visible_fraction) < visible_fraction_needed:
        return "shadowed"
    return "tilted"


class ImageSearch:
    """Feed frames with `observe`; `step` gives the sweep offset (m, along the probe y)
    and the tilt correction (rad, about the probe y) to add to the point's pose."""

    def __init__(self, profile: OperatorProfile, tilt_sign: float = 1.0) -> None:
        self.profile = profile
        self.tilt_sign = tilt_sign
        self.mode: Mode = "hold"
        self.offset_m = 0.0
        self.angle_rad = 0.0
        self._frame: Any = None
        self._frame_t = -math.inf
        self._bad: Judgement | None = None
        self._bad_since = 0.0
        self._previous_tilt: float | None = None
        self._last_flip_t = -math.inf
        self._start_sweep(0.0)

    def observe(self, frame: Any, t_s: float) -> None:
        if self.mode == "tilt" and bool(frame.in_contact):
            tilt = abs(float(frame.pleura_tilt_rad))
            worse = self._previous_tilt is not None and tilt > self._previous_tilt + WORSE_BY_RAD
            if worse and t_s - self._last_flip_t >= self.profile.reaction_s:
                self.tilt_sign = -self.tilt_sign
                self._last_flip_t = t_s
            self._previous_tilt = tilt
        if self.mode == "sweep":
            visible = float(frame.pleura_visible_fraction)
            if visible > self._best_visible:
                self._best_visible, self._best_offset = visible, self.offset_m
        self._frame, self._frame_t = frame, t_s

    def step(self, t_s: float, dt: float) -> tuple[float, float]:
        judgement: Judgement = "good"
        if self._frame is not None and t_s - self._frame_t <= FRAME_STALE_S:
            judgement = judge(self._frame, self.profile.visible_fraction_needed)
        self._decide(judgement, t_s)
        if self.mode == "sweep":
            self._sweep(t_s, dt)
        elif self.mode == "tilt" and self._frame is not None:
            self._rotate(dt)
        return self.offset_m, self.angle_rad

    def _decide(self, judgement: Judgement, t_s: float) -> None:
        if judgement in ("good", "no_contact"):
            self._bad = None
            self.mode = "hold"
            return
        if judgement != self._bad:
            self._bad, self._bad_since = judgement, t_s
        found_line = self.mode == "sweep" and judgement == "tilted"
        if t_s - self._bad_since < self.profile.reaction_s and not found_line:
            return
        wanted: Mode = "sweep" if judgement == "shadowed" else "tilt"
        if wanted != self.mode:
            if wanted == "sweep":
                self._start_sweep(t_s)
            else:
                self._previous_tilt = None
            self.mode = wanted

    def _start_sweep(self, t_s: float) -> None:
        self._centre = self.offset_m
        self._phase = 0.0
        self._sweep_t0 = t_s
        self._best_visible = -1.0
        self._best_offset = self.offset_m

    def _sweep(self, t_s: float, dt: float) -> None:
        p = self.profile
        if t_s - self._sweep_t0 >= p.search_patience_s:
            best = max(-p.sweep_amplitude_max_m, min(p.sweep_amplitude_max_m, self._best_offset))
            kept = (self._best_visible, self._best_offset)
            self._start_sweep(t_s)
            self._centre = best
            self._best_visible, self._best_offset = kept
        self._phase += 2.0 * math.pi * dt / p.sweep_period_s
        cycles = self._phase / (2.0 * math.pi)
        growth = min(1.0, cycles / max(1, p.sweep_cycles))
        amplitude = p.sweep_amplitude_min_m + growth * (
            p.sweep_amplitude_max_m - p.sweep_amplitude_min_m
        )
        desired = self._centre + amplitude * math.sin(self._phase)
        max_step = 2.0 * math.pi * p.sweep_amplitude_max_m / p.sweep_period_s * dt
        self.offset_m += max(-max_step, min(max_step, desired - self.offset_m))

    def _rotate(self, dt: float) -> None:
        p = self.profile
        tilt = float(self._frame.pleura_tilt_rad)
        self.angle_rad -= self.tilt_sign * p.tilt_rate_per_s * tilt * dt
        limit = p.max_tilt_correction_rad
        self.angle_rad = max(-limit, min(limit, self.angle_rad))
