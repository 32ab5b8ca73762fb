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
NOISE_FIELDS = 8
NOISE_SHIFT_ROWS = 64
"""The noise floor is drawn from a bank of fields and row shifts made once: drawing 32 k
normal numbers a frame costs more than the rest of the image."""


def log_compression_table(echo: EchoModel) -> np.ndarray:
    """Grey level (u1) of every float32 amplitude, indexed by its upper 16 bits (sign,
    exponent and 7 mantissa bits: steps of 0.07 dB), so log compression is one lookup."""
    high = np.arange(1 << 16, dtype=np.uint32)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        centre = ((high << 16) | 0x8000).view(np.float32).astype(np.float64)
        db = 20.0 * np.log10(centre)
        grey = (db - echo.gain_db + echo.dynamic_range_db) * (255.0 / echo.dynamic_range_db)
    grey = np.where(np.isfinite(grey) & (centre > 0), grey, 0.0)
    grey[high >= 0x7F80] = 0.0  # negative, inf, nan
    return np.clip(grey, 0.0, 255.0).astype(np.uint8)


class BModeRenderer:
    """Renders `ImagedLines` to a u1 image of shape (array.samples, array.lines)."""

    def __init__(
        self, array: LinearArray | None = None, echo: EchoModel | None = None, seed: int = 0
    ) -> None:
        self.array = array = array or LinearArray()
        self.echo = echo = echo or EchoModel()
        rng = np.random.default_rng(seed)
        self.dz = array.sample_m
        self.z = array.depth_axis_m[:, None].astype(np.float32)
        rows = int(np.ceil(array.samples * TEXTURE_MARGIN)) + 2
        self._rows = rows
        speckle = speckle_texture(rng, rows, array.lines).astype(np.float32)
        self._speckle = speckle
        # Muscle: speckle modulated by fibre-bundle striations that wander a little laterally.
        depth = (np.arange(rows) * self.dz)[:, None]
        wander = 0.0004 * np.sin(np.linspace(0, 2 * np.pi, array.lines) * rng.uniform(0.5, 1.5))
        phase = 2 * np.pi * (depth + wander[None, :]) / echo.striation_m
        muscle = speckle * (0.75 + 0.6 * np.maximum(np.cos(phase), 0.0) ** 6)
        self._speckle_flat = speckle.ravel()
        self._muscle_flat = (echo.muscle * muscle).astype(np.float32).ravel()
        self._columns = np.arange(array.lines, dtype=np.int32)[None, :]
        att = 10.0 ** (-echo.attenuation_db_per_cm * array.depth_axis_m * 100.0 / 20.0)
        self._attenuation = att[:, None].astype(np.float32)
        self._offsets = np.arange(-PULSE_HALF_ROWS, PULSE_HALF_ROWS + 1)[:, None]
        noise_rng = np.random.default_rng([seed, 1])
        shape = (NOISE_FIELDS, array.samples + NOISE_SHIFT_ROWS, array.lines)
        self._noise = (echo.noise * np.abs(noise_rng.standard_normal(shape))).astype(np.float32)
        self._noise_rng = noise_rng
        self._lut = log_compression_table(echo)
        self.frames = 0

    def _pulses(
        self, speckle: np.ndarray, depth_m: np.ndarray, strength: np.ndarray, sigma_m: np.ndarray
    ) -> np.ndarray:
        """Bright interfaces, all at once: (P, L) image depths (inf: none), strengths and
        axial widths, as axial Gaussian pulses textured by the speckle on a few rows each.
        Returns their sum over the image (flattened)."""
        samples, n_lines = self.array.samples, self.array.lines
        which, cols = np.nonzero(np.isfinite(depth_m) & (strength > 0.0))
        centre = depth_m[which, cols] / self.dz - 0.5  # fractional row
        rows = np.floor(centre).astype(np.int64)[None, :] + self._offsets
        u = (rows - centre[None, :]) * (self.dz / sigma_m[which, cols][None, :])
        weight = strength[which, cols][None, :] * np.exp(-u * u)
        flat = rows * n_lines + cols[None, :]
        inside = (rows >= 0) & (rows < samples)
        flat, weight = flat[inside], weight[inside]
        texture = 0.6 + 0.4 * np.minimum(np.take(speckle, flat), 2.5)
        return np.bincount(flat, weight * texture, minlength=samples * n_lines)

    def render(self, lines: ImagedLines) -> np.ndarray:
        array, echo = self.array, self.echo
        self.frames += 1
        if not lines.coupled.any():
            return np.zeros((array.samples, array.lines), np.uint8)
        f32 = np.float32
        scale = lines.scale.astype(f32)[None, :]
        wall = lines.wall_rest_m.astype(f32)[None, :]
        below_skin = self.z - lines.gel_m.astype(f32)[None, :]
        # Rest depth below the skin: compressed within the wall, shifted below it.
        rest = np.minimum(below_skin / scale, below_skin + wall * (1 - scale))
        row = np.clip(rest * f32(1.0 / self.dz), 0, self._rows - 1).astype(np.int32)
        flat = row * np.int32(array.lines) + self._columns
        speckle = np.take(self._speckle_flat, flat)
        muscle = np.take(self._muscle_flat, flat)
        fat_end = np.minimum(echo.fat_fraction * wall, f32(0.012))
        superficial = speckle * (
            f32(echo.fat) + f32(echo.dermis - echo.fat) * (rest < echo.dermis_m)
        )
        tissue = muscle + (superficial - muscle) * (rest < fat_end)
        amplitude = tissue * ((rest >= 0) & (rest < wall))
        # Below the pleura (where it is the first thing met): aerated lung.
        lung = (lines.pleura_echo > 0.0)[None, :] & (rest >= wall)
        amplitude += f32(echo.lung_haze) * speckle * lung
        # Bright interfaces: fascia, bone surface, pleura and its A-line repeats.
        sigma = echo.surface_sigma_m
        depths = [
            lines.gel_m + np.minimum(echo.fat_fraction * lines.wall_rest_m, 0.012) * lines.scale
        ]
        strengths = [np.full(array.lines, echo.fascia)]
        sigmas = [sigma * lines.scale]
        has_rib = np.isfinite(lines.rib_m) & (lines.rib_m <= lines.pleura_m)
        depths.append(np.where(has_rib, lines.rib_m, np.inf))
        strengths.append(np.full(array.lines, echo.bone_surface))
        sigmas.append(np.full(array.lines, sigma))
        echo_strength = lines.pleura_echo
        if echo_strength.any():
            pleura = np.where(echo_strength > 0.0, lines.pleura_m, np.inf)
            strength = echo.pleura * echo_strength
            for k in range(1, echo.a_lines + 2):
                repeat = strength * (echo.a_line_ratio * echo_strength) ** (k - 1)
                if repeat.max() < 1e-3:
                    break
                depths.append(k * pleura)
                strengths.append(repeat)
                sigmas.append(np.full(array.lines, sigma))
        bright = self._pulses(speckle, np.array(depths), np.array(strengths), np.array(sigmas))
        amplitude += bright.reshape(amplitude.shape).astype(f32)
        amplitude *= self._attenuation
        field = self._noise_rng.integers(NOISE_FIELDS)
        shift = self._noise_rng.integers(NOISE_SHIFT_ROWS)
        amplitude += self._noise[field, shift : shift + array.samples]
        amplitude *= lines.coupled[None, :]
        return np.take(self._lut, amplitude.view(np.uint32) >> 16)
