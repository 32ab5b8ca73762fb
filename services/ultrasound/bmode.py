"""B-mode image synthesis from the imaged scan lines: pure numpy, seeded, a few ms a frame.

Per pixel (rows = image depth, columns = scan lines), a relative echo amplitude:
- soft tissue from the skin to the first bone or the pleura, as speckle: a bright dermis,
  darker subcutaneous fat, a bright fascia, then muscle with horizontal striations. The
  speckle texture is fixed in the tissue's rest depth, so pressing moves it with the tissue;
- a rib (or the sternum): a bright surface where the line meets it and a full acoustic shadow
  beneath (bone reflects and absorbs nearly everything);
- the pleura: a bright line, weaker as the beam leaves its normal (specular), and below it
  aerated lung: faint haze and A-lines, repeats of the face–pleura distance, each weaker by the
  reflection ratio and the angle factor again;
- attenuation with depth, then an electronic noise floor, then log compression to u1.
Uncoupled lines (and every line out of contact) are black.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter

from services.ultrasound.echo_model import EchoModel
from services.ultrasound.imaged_lines import ImagedLines
from services.ultrasound.linear_array import LinearArray

TEXTURE_MARGIN = 1.4
"""The tissue texture covers rest depths up to this times the image depth (compression)."""


def speckle_texture(rng: np.random.Generator, rows: int, cols: int) -> np.ndarray:
    """Fully developed speckle: the envelope of a band-limited complex Gaussian field, mean 1.

    Axial correlation of about one pulse length, lateral of about one beam width."""
    field = rng.standard_normal((rows, cols)) + 1j * rng.standard_normal((rows, cols))
    smooth = gaussian_filter(field.real, (1.0, 1.2)) + 1j * gaussian_filter(field.imag, (1.0, 1.2))
    envelope = np.abs(smooth)
    return envelope / envelope.mean()


PULSE_HALF_ROWS = 4
"""Rows each side of an interface that its pulse reaches (several of `surface_sigma_m`)."""


class BModeRenderer:
    """Renders `ImagedLines` to a u1 image of shape (array.samples, array.lines)."""

    def __init__(
        self, array: LinearArray | None = None, echo: EchoModel | None = None, seed: int = 0
    ) -> None:
        self.array = array = array or LinearArray()
        self.echo = echo = echo or EchoModel()
        rng = np.random.default_rng(seed)
        self._noise_rng = np.random.default_rng([seed, 1])
        self.dz = array.sample_m
        self.z = array.depth_axis_m[:, None].astype(np.float32)
        rows = int(np.ceil(array.samples * TEXTURE_MARGIN)) + 2
        self._rows = rows
        self._speckle = speckle_texture(rng, rows, array.lines).astype(np.float32)
        # Muscle: speckle modulated by fibre-bundle striations that wander a little laterally.
        depth = (np.arange(rows) * self.dz)[:, None]
        wander = 0.0004 * np.sin(np.linspace(0, 2 * np.pi, array.lines) * rng.uniform(0.5, 1.5))
        phase = 2 * np.pi * (depth + wander[None, :]) / echo.striation_m
        muscle = self._speckle * (0.75 + 0.6 * np.maximum(np.cos(phase), 0.0) ** 6)
        self._muscle = muscle.astype(np.float32)
        self._columns = np.arange(array.lines)[None, :]
        att = 10.0 ** (-echo.attenuation_db_per_cm * array.depth_axis_m * 100.0 / 20.0)
        self._attenuation = att[:, None].astype(np.float32)
        self._offsets = np.arange(-PULSE_HALF_ROWS, PULSE_HALF_ROWS + 1)[:, None]
        self.frames = 0

    def _add_pulse(
        self,
        amplitude: np.ndarray,
        speckle: np.ndarray,
        depth_m: np.ndarray,
        strength: np.ndarray,
        sigma_m: np.ndarray | float,
    ) -> None:
        """Add a bright interface at image depth `depth_m` per line (inf: none) of
        `strength`: an axial Gaussian pulse, textured by the speckle, on a few rows only."""
        sigma_m = np.broadcast_to(np.asarray(sigma_m, float), depth_m.shape)
        cols = np.flatnonzero(np.isfinite(depth_m) & (strength > 0.0))
        if len(cols) == 0:
            return
        centre = depth_m[cols] / self.dz - 0.5  # fractional row
        rows = np.floor(centre).astype(np.int64)[None, :] + self._offsets
        cols2 = np.broadcast_to(cols[None, :], rows.shape)
        inside = (rows >= 0) & (rows < amplitude.shape[0])
        rows, cols2 = rows[inside], cols2[inside]
        u = (rows - np.broadcast_to(centre[None, :], inside.shape)[inside]) * self.dz
        u /= np.broadcast_to(sigma_m[cols][None, :], inside.shape)[inside]
        weight = np.broadcast_to(strength[cols][None, :], inside.shape)[inside] * np.exp(-u * u)
        texture = 0.6 + 0.4 * np.minimum(speckle[rows, cols2], 2.5)
        amplitude[rows, cols2] += (weight * texture).astype(np.float32)

    def render(self, lines: ImagedLines) -> np.ndarray:
        array, echo = self.array, self.echo
        self.frames += 1
        if not lines.coupled.any():
            return np.zeros((array.samples, array.lines), np.uint8)
        z = self.z
        # Rest depth below the skin of each pixel: compressed within the wall, then not.
        scale = lines.scale.astype(np.float32)[None, :]
        wall = lines.wall_rest_m.astype(np.float32)[None, :]
        below_skin = z - lines.gel_m.astype(np.float32)[None, :]
        rest = np.where(
            below_skin < wall * scale, below_skin / scale, below_skin - wall * (scale - 1.0)
        )
        row = np.clip((rest * (1.0 / self.dz)).astype(np.int32), 0, self._rows - 1)
        speckle = self._speckle[row, self._columns]
        fat_end = np.minimum(echo.fat_fraction * wall, 0.012)
        tissue = np.where(
            rest < fat_end,
            np.where(rest < echo.dermis_m, np.float32(echo.dermis), np.float32(echo.fat)) * speckle,
            echo.muscle * self._muscle[row, self._columns],
        )
        lung = (lines.pleura_echo > 0.0)[None, :] & (rest >= wall)
        amplitude = np.where(
            (rest >= 0.0) & (rest < wall),
            tissue,
            np.where(lung, np.float32(echo.lung_haze) * speckle, np.float32(0.0)),
        )
        # Bright interfaces: fascia, bone surface, pleura and its A-line repeats.
        fascia = (
            lines.gel_m + np.minimum(echo.fat_fraction * lines.wall_rest_m, 0.012) * lines.scale
        )
        ones = np.ones(array.lines)
        sigma = echo.surface_sigma_m
        self._add_pulse(amplitude, speckle, fascia, echo.fascia * ones, sigma * lines.scale)
        has_rib = np.isfinite(lines.rib_m) & (lines.rib_m <= lines.pleura_m)
        self._add_pulse(
            amplitude,
            speckle,
            np.where(has_rib, lines.rib_m, np.inf),
            echo.bone_surface * ones,
            sigma,
        )
        echo_strength = lines.pleura_echo
        if echo_strength.any():
            pleura = np.where(echo_strength > 0.0, lines.pleura_m, np.inf)
            strength = echo.pleura * echo_strength
            self._add_pulse(amplitude, speckle, pleura, strength, sigma)
            for k in range(2, echo.a_lines + 2):
                repeat = strength * (echo.a_line_ratio * echo_strength) ** (k - 1)
                if repeat.max() < 1e-3:
                    break
                self._add_pulse(amplitude, speckle, k * pleura, repeat, sigma)
        amplitude *= self._attenuation
        noise = self._noise_rng.standard_normal((array.samples, array.lines), np.float32)
        amplitude += echo.noise * np.abs(noise)
        amplitude[:, ~lines.coupled] = 0.0
        db = 20.0 * np.log10(amplitude + np.float32(1e-9))
        grey = (db - (echo.gain_db - echo.dynamic_range_db)) * (255.0 / echo.dynamic_range_db)
        return np.clip(grey, 0.0, 255.0).astype(np.uint8)
