"""Slow drift of a hand that means to stay still: a smooth mean-reverting offset of the intent.

A person holding a probe in place wanders by a millimetre or a few over seconds and corrects
when the image or the view says so. The offset is an Ornstein–Uhlenbeck process (time constant
τ) seen through a first-order low-pass (`smoothing_s`), so it wanders without the per-cycle
roughness of a random walk; its stationary standard deviation per axis is `std_m`. Sampled
exactly at any step length.
"""

from __future__ import annotations

import math

import numpy as np


class HandDrift:
    def __init__(
        self,
        std_m: float,
        time_constant_s: float,
        rng: np.random.Generator,
        smoothing_s: float = 0.5,
    ) -> None:
        if std_m < 0.0 or time_constant_s <= 0.0 or smoothing_s <= 0.0:
            raise ValueError("drift needs std >= 0 and positive time constants")
        self.std_m = float(std_m)
        self.time_constant_s = float(time_constant_s)
        self.smoothing_s = float(smoothing_s)
        # An OU of variance σ_u² through a low-pass of time constant τ_s has variance
        # σ_u² τ / (τ + τ_s): scale the source so the output has std_m.
        self._source_std = self.std_m * math.sqrt((time_constant_s + smoothing_s) / time_constant_s)
        self._rng = rng
        self._noise = np.empty((0, 3))
        self._used = 0
        self._source = np.zeros(3)
        self.offset = np.zeros(3)

    def step(self, dt: float) -> np.ndarray:
        if dt > 0.0 and self.std_m > 0.0:
            decay = math.exp(-dt / self.time_constant_s)
            noise = self._source_std * math.sqrt(1.0 - decay * decay)
            self._source = decay * self._source + noise * self._normal()
            self.offset = self.offset + (1.0 - math.exp(-dt / self.smoothing_s)) * (
                self._source - self.offset
            )
        return self.offset

    def _normal(self) -> np.ndarray:
        """Standard normal 3-vectors drawn a thousand at a time (one draw costs µs)."""
        if self._used >= len(self._noise):
            self._noise = self._rng.standard_normal((1000, 3))
            self._used = 0
        self._used += 1
        return self._noise[self._used - 1]
