"""The simulated transducer: a linear array and its imaging preset.

Lines are parallel to the probe axis (TCP z), spread along TCP x across the array's width, as in
a real linear array; samples run down each line to the preset's depth. The defaults are the
paper's chest preset: about 40 mm wide, 7 cm deep.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LinearArray:
    width_m: float = 0.040
    depth_m: float = 0.070
    lines: int = 128
    """Scan lines (image columns)."""
    samples: int = 256
    """Samples per line (image rows), top = probe face."""

    def __post_init__(self) -> None:
        if self.width_m <= 0 or self.depth_m <= 0 or self.lines < 2 or self.samples < 2:
            raise ValueError("a linear array needs a positive size and at least 2 × 2 samples")

    @property
    def lateral_m(self) -> np.ndarray:
        """Lateral position of each line along TCP x, centred on the face centre."""
        pitch = self.width_m / self.lines
        return (np.arange(self.lines) + 0.5) * pitch - 0.5 * self.width_m

    @property
    def sample_m(self) -> float:
        """Depth spacing of the samples."""
        return self.depth_m / self.samples

    @property
    def depth_axis_m(self) -> np.ndarray:
        """Depth of each image row below the face (row centres)."""
        return (np.arange(self.samples) + 0.5) * self.sample_m
