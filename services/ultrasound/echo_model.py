"""Acoustic parameters of the simulated chest wall and lung (a B-mode model, not a wave model).

Amplitudes are relative echo strengths before log compression. The pleura is a specular
reflector (soft tissue against air reflects almost everything): its echo falls off with the
angle between the beam and its normal, as a Gaussian of width `specular_width_rad`; A-lines
are the same echo bouncing between face and pleura, so each repeat loses the reflection ratio
and the angle factor again. Attenuation is the net loss after time-gain compensation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EchoModel:
    attenuation_db_per_cm: float = 1.2
    """Net round-trip loss with depth after TGC (soft tissue ~0.5 dB/cm/MHz one way, 5 MHz)."""
    dynamic_range_db: float = 50.0
    gain_db: float = 6.0
    """Echo level (dB re the pleura at normal incidence) shown as full white."""
    dermis: float = 0.45
    dermis_m: float = 0.002
    fat: float = 0.12
    fat_fraction: float = 0.35
    """Share of the chest wall (skin to bone) that is subcutaneous fat; the rest is muscle."""
    muscle: float = 0.22
    striation_m: float = 0.0012
    """Spacing of the bright fibre-bundle striations in muscle."""
    fascia: float = 0.3
    bone_surface: float = 1.3
    pleura: float = 1.0
    specular_width_rad: float = np.radians(24.0)
    """The pleura echo is exp(−(θ/width)²) of its normal-incidence value: half at 20°."""
    a_line_ratio: float = 0.5
    """Echo lost per face–pleura round trip (face and pleura reflection together)."""
    a_lines: int = 4
    lung_haze: float = 0.012
    """Faint scatter below the pleura (reverberation clutter in aerated lung)."""
    noise: float = 0.002
    """Electronic noise floor, fresh every frame."""
    surface_sigma_m: float = 0.0004
    """Axial half-thickness of a bright interface (pulse length)."""

    def specular(self, incidence_rad: np.ndarray) -> np.ndarray:
        return np.exp(-((np.asarray(incidence_rad) / self.specular_width_rad) ** 2))
