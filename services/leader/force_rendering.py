"""The wrench the leader renders on the operator's hand, every cycle (1 kHz).

    W = g_d · g_c · F_ee  +  g_cue · [F_c ; T_c],  saturated per axis

- F_ee: the follower's measured external wrench at the TCP (FollowerState.wrench, base frame):
  what the skin does to the probe, felt as is (transparent force feedback).
- F_c = a sin(φ) along the probe axis (the TCP z of the latest state, in the base frame),
  while a position constraint is active, synthesised here by `services.vf.cues.
  CueSynthesiser` from the activation and the parameters a, h the follower sends in VFStatus
  (its VFParams): a delayed, jittered 1 kHz stream cannot carry an 80 Hz wave.
- T_c = b ω_err while an orientation constraint is active (b from VFStatus too): a torque that
  pulls the hand toward the feasible orientation.
- g_d, delay attenuation (on by default): without a passivity layer, force feedback delayed by
  d injects energy into the loop hand–device–robot–skin: the hand (damping b_h) is pushed by a
  contact force that answers where it was d seconds ago, and above a contact stiffness of
  about b_h / d the loop rings and can go unstable. Until a passivity layer exists the contact
  force is scaled by g_d = 1 / (1 + d / τ) (τ = 50 ms ≈ b_h / k_contact for a relaxed hand,
  25 N·s/m, on the robot's 1000 N/m in series with the skin), which keeps g_d · k_contact · d
  below b_h at any delay. The cues are not attenuated: the vibration is synthesised locally and
  T_c's gain (0.2 N·m/rad) is far below the hand's own rotational stiffness.
- g_c, freshness: when no state arrived for `stale_after_s`, everything that came from the
  follower fades linearly to zero over `fade_s` (a lost link must not leave a force on).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from services.geometry import so3
from services.vf.cues import ZERO_WRENCH, CueSynthesiser, Wrench


@dataclass(frozen=True)
class RenderingParams:
    contact_gain: float = 1.0
    """Scale of the measured wrench F_ee."""
    cue_gain: float = 1.0
    """Scale of the cues F_c and T_c."""
    force_limit_n: float = 10.0
    """Per-axis force limit of the device (the paper's 10 N per axis)."""
    torque_limit_nm: float = 1.0
    """Per-axis torque limit; set it to what the device can render."""
    attenuate_with_delay: bool = True
    delay_time_constant_s: float = 0.05
    """τ in g_d = 1 / (1 + d / τ)."""
    delay_smoothing_s: float = 0.5
    """Time constant with which g_d follows a new delay (jitter must not modulate the force)."""
    stale_after_s: float = 0.05
    fade_s: float = 0.1
    cue_ramp_s: float = 0.005


@dataclass(frozen=True)
class RenderedWrench:
    """One cycle's output and its parts (for the GUI, logs and tests)."""

    wrench: Wrench
    """Contact plus cues, saturated: what the device renders (base frame)."""
    contact: Wrench
    """The measured wrench after the contact gain, delay attenuation and freshness."""
    cue: Wrench
    delay_gain: float
    freshness: float
    saturated: bool


def delay_gain(one_way_delay_s: float, time_constant_s: float) -> float:
    """g_d = 1 / (1 + d / τ): 1 without delay, 1/2 at d = τ, about τ/d for long delays."""
    return 1.0 / (1.0 + max(0.0, one_way_delay_s) / time_constant_s)


def _fade(age_s: float, stale_after_s: float, fade_s: float) -> float:
    if age_s <= stale_after_s:
        return 1.0
    if fade_s <= 0.0:
        return 0.0
    return max(0.0, 1.0 - (age_s - stale_after_s) / fade_s)


class ForceRenderer:
    """Feed it the follower's state and VF status as they arrive, ask for `render(t)` each
    cycle. Pure: times are the caller's clock in ns."""

    def __init__(self, params: RenderingParams | None = None, delay_s: float = 0.0) -> None:
        self.params = params or RenderingParams()
        self._delay_s = float(delay_s)
        self._gain = self._target_gain()
        self._state: Any = None
        self._state_t: int | None = None
        self._vf: Any = None
        self._vf_t: int | None = None
        self._cues = CueSynthesiser(self.params.cue_ramp_s)
        self._last_t: int | None = None

    # -- inputs -----------------------------------------------------------------------------
    def on_state(self, state: Any, t_ns: int) -> None:
        """A FollowerState (or anything with `wrench`, `tcp_orientation`) received at t_ns."""
        self._state, self._state_t = state, t_ns

    def on_vf(self, vf: Any, t_ns: int) -> None:
        """A VFStatus received at t_ns."""
        self._vf, self._vf_t = vf, t_ns

    def set_delay(self, one_way_s: float) -> None:
        """The link's one-way delay: RTT/2 measured, or the configured expected delay."""
        self._delay_s = max(0.0, float(one_way_s))

    @property
    def delay_s(self) -> float:
        return self._delay_s

    def _target_gain(self) -> float:
        p = self.params
        if not p.attenuate_with_delay:
            return 1.0
        return delay_gain(self._delay_s, p.delay_time_constant_s)

    # -- output -----------------------------------------------------------------------------
    def render(self, t_ns: int) -> RenderedWrench:
        p = self.params
        first = self._last_t is None
        dt = 0.0 if self._last_t is None else max(0.0, (t_ns - self._last_t) / 1e9)
        self._last_t = t_ns
        self._follow_delay(dt, first)

        fresh_state = (
            0.0
            if self._state_t is None
            else _fade((t_ns - self._state_t) / 1e9, p.stale_after_s, p.fade_s)
        )
        fresh_vf = (
            0.0
            if self._vf_t is None
            else _fade((t_ns - self._vf_t) / 1e9, p.stale_after_s, p.fade_s)
        )
        contact = ZERO_WRENCH
        if fresh_state > 0.0:
            g = p.contact_gain * self._gain * fresh_state
            contact = tuple(g * float(v) for v in self._state.wrench)
        cue = self._cue(dt, min(fresh_state, fresh_vf))
        f, m = p.force_limit_n, p.torque_limit_nm
        total = [a + b for a, b in zip(contact, cue, strict=True)]
        clipped = tuple(
            max(-lim, min(lim, v)) for v, lim in zip(total, (f, f, f, m, m, m), strict=True)
        )
        return RenderedWrench(
            wrench=clipped,  # type: ignore[arg-type]
            contact=contact,  # type: ignore[arg-type]
            cue=cue,
            delay_gain=self._gain,
            freshness=fresh_state,
            saturated=any(a != b for a, b in zip(clipped, total, strict=True)),
        )

    def wrench(self, t_ns: int) -> tuple[float, ...]:
        """`render(t_ns).wrench`: what to hand to `LeaderDevice.render`."""
        return self.render(t_ns).wrench

    def _follow_delay(self, dt: float, first: bool) -> None:
        target = self._target_gain()
        tc = self.params.delay_smoothing_s
        if first or tc <= 0.0:
            self._gain = target
        else:
            self._gain += (target - self._gain) * (1.0 - math.exp(-dt / tc))

    def _cue(self, dt: float, freshness: float) -> Wrench:
        return self._cues.step(dt, self._vf, self._probe_axis, freshness, self.params.cue_gain)

    def _probe_axis(self) -> tuple[float, float, float]:
        """The probe's axis (TCP z) of the latest state, in the base frame."""
        return so3.z_axis(so3.unit(self._state.tcp_orientation))
