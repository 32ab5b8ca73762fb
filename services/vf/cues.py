"""Haptic cues of the fixtures (paper, §Visual and Vibrotactile Feedback): the one home.

F_c = a sin(φ) along the probe axis while a position constraint is active; T_c = b ω_err
while an orientation constraint is active, ω_err the axis-angle vector from the operator's
reference to the constrained orientation (restoring: it pulls the hand toward the feasible
pose). The follower sends the activations and its parameters (a, h, b from its `VFParams`) in
VFStatus; the leader synthesises the 80 Hz wave with a `CueSynthesiser` on its own clock,
because a delayed, jittered 1 kHz stream cannot carry an 80 Hz waveform.

The paper writes F_c = [0, 0, a sin(2π h t)] in the tool frame; the probe axis is what the
stylus in the operator's hand stands for, so the vibration is felt along it whatever the
probe's orientation. φ advances by 2π h dt and never resets, so the wave stays continuous
when the activation toggles or h changes; an envelope of `ramp_s` fades it in and out instead
of switching it mid-cycle.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from services.vf.params import VFParams

Wrench = tuple[float, float, float, float, float, float]
ZERO_WRENCH: Wrench = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class CueParameters:
    """What the operator feels of the fixtures, as the follower's VFParams set it (their
    defaults are the paper's: 0.45 N, 80 Hz, 0.2 N·m/rad)."""

    amplitude_n: float
    """a: amplitude of the vibrotactile force."""
    frequency_hz: float
    """h: its frequency."""
    torque_gain: float
    """b: N·m per rad of orientation error."""

    @classmethod
    def of(cls, params: VFParams) -> CueParameters:
        return cls(params.cue_amplitude_n, params.cue_frequency_hz, params.cue_torque_gain)

    def status_fields(self) -> dict[str, float]:
        """The VFStatus fields that carry them to the leader."""
        return {
            "cue_amplitude_n": float(self.amplitude_n),
            "cue_frequency_hz": float(self.frequency_hz),
            "cue_torque_gain": float(self.torque_gain),
        }


class CueSynthesiser:
    """The cue wrench, cycle by cycle, from the latest activations and parameters."""

    def __init__(self, ramp_s: float = 0.005) -> None:
        self.ramp_s = ramp_s
        self.phase = 0.0
        self.envelope = 0.0

    def step(
        self,
        dt: float,
        status: Any | None,
        probe_axis: Callable[[], tuple[float, float, float]],
        freshness: float,
        gain: float = 1.0,
    ) -> Wrench:
        """Advance by `dt` seconds and return [F_c ; T_c] (base frame) × `gain` × `freshness`.

        `status`: the latest VFStatus (None before the first). `probe_axis()`: the probe's z
        in the base frame, asked only while the cue vibrates. `freshness` ≤ 0 (nothing fresh
        from the follower) renders no cue, though the phase and the envelope still move on."""
        frequency = float(status.cue_frequency_hz) if status is not None else 0.0
        self.phase = (self.phase + 2.0 * math.pi * frequency * dt) % (2.0 * math.pi)
        vibrating = status is not None and bool(status.position_active) and freshness > 0.0
        if self.ramp_s <= 0.0:
            self.envelope = 1.0 if vibrating else 0.0
        else:
            step = dt / self.ramp_s
            self.envelope = min(1.0, max(0.0, self.envelope + (step if vibrating else -step)))
        if status is None or freshness <= 0.0:
            return ZERO_WRENCH
        g = gain * freshness
        fx = fy = fz = tx = ty = tz = 0.0
        if self.envelope > 0.0:
            ax, ay, az = probe_axis()
            magnitude = g * self.envelope * float(status.cue_amplitude_n) * math.sin(self.phase)
            fx, fy, fz = magnitude * ax, magnitude * ay, magnitude * az
        if bool(status.orientation_active):
            b = g * float(status.cue_torque_gain)
            ex, ey, ez = status.orientation_error
            tx, ty, tz = b * ex, b * ey, b * ez
        return (fx, fy, fz, tx, ty, tz)
