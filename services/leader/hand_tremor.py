"""Physiological tremor of the hand: a few seeded sinusoids in the 8–12 Hz band, as a force.

Tremor is specified as the displacement it causes (about 0.1–0.3 mm RMS at 8–12 Hz), but it
arises as a muscle force on the hand's mechanics. Each component's force is the displacement
wanted times the free hand's impedance at that frequency, so a free hand trembles by the
specified amount and a hand pushed on by the device (a stiffer loop) trembles less, as a real
one does.
"""

from __future__ import annotations

import math

import numpy as np

from services.leader.hand_model import HandImpedance


class HandTremor:
    """`force(t_s)`: the tremor force (N, 3 axes) at time t_s."""

    def __init__(
        self,
        rms_m: float,
        band_hz: tuple[float, float],
        impedance: HandImpedance,
        rng: np.random.Generator,
        components: int = 3,
    ) -> None:
        low, high = band_hz
        if not 0.0 < low <= high:
            raise ValueError("the tremor band must be 0 < low <= high")
        self.frequencies_hz = rng.uniform(low, high, size=(components, 3))
        self.phases = rng.uniform(0.0, 2.0 * math.pi, size=(components, 3))
        per_component = rms_m * math.sqrt(2.0 / components)  # K sines of amplitude a: a√(K/2)
        gain = np.vectorize(lambda f: 1.0 / impedance.displacement(f))(self.frequencies_hz)
        self.amplitudes_n = per_component * gain
        self._omega = 2.0 * math.pi * self.frequencies_hz

    def force(self, t_s: float) -> np.ndarray:
        return (self.amplitudes_n * np.sin(self._omega * t_s + self.phases)).sum(axis=0)
