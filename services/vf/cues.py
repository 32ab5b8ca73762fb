"""Haptic cues of the fixtures (paper, §Visual and Vibrotactile Feedback).

F_c = [0, 0, a sin(2π h t)] while a position constraint is active; T_c = b ω_err while an
orientation constraint is active, ω_err the axis-angle vector from the operator's reference
to the constrained orientation (restoring: it pulls the hand toward the feasible pose). The
follower publishes activations and parameters; the leader synthesises the 80 Hz wave with
`vibrotactile_force` on its own clock, because a delayed, jittered 1 kHz stream cannot carry
an 80 Hz waveform.
"""

from __future__ import annotations

import math

Wrench = tuple[float, float, float, float, float, float]


def vibrotactile_force(active: bool, amplitude_n: float, frequency_hz: float, t: float) -> float:
    """z force of the vibrotactile cue at time t (seconds, any clock of the renderer)."""
    if not active:
        return 0.0
    return amplitude_n * math.sin(2.0 * math.pi * frequency_hz * t)


def orientation_torque(
    active: bool, gain: float, omega_err: tuple[float, float, float]
) -> tuple[float, float, float]:
    if not active:
        return (0.0, 0.0, 0.0)
    return (gain * omega_err[0], gain * omega_err[1], gain * omega_err[2])


def cue_wrench(
    position_active: bool,
    orientation_active: bool,
    omega_err: tuple[float, float, float],
    t: float,
    amplitude_n: float = 0.45,
    frequency_hz: float = 80.0,
    torque_gain: float = 0.2,
) -> Wrench:
    """W_c = [F_c, T_c]; both parts independent, both present when both are active."""
    fz = vibrotactile_force(position_active, amplitude_n, frequency_hz, t)
    tx, ty, tz = orientation_torque(orientation_active, torque_gain, omega_err)
    return (0.0, 0.0, fz, tx, ty, tz)
