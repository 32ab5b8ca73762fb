"""Probe–skin contact: which lines couple, whether the probe is in contact, how much it presses.

Sound needs a coupling medium: a line images only where the skin is at the face or within the
thin gel layer in front of it (a real probe lifted by a few millimetres at one edge shows a
black band there). The frame is in contact when the face touches the ground-truth skin at its
centre (within `touch_tolerance_m`), or when the measured normal force says it presses and the
skin is within the gel layer (a force against nothing is not contact). How much pressing
compresses the tissue comes from the indentation itself (imaged_lines.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.ultrasound.scan_geometry import ScanLines


@dataclass(frozen=True)
class ContactModel:
    touch_tolerance_m: float = 0.001
    gel_layer_m: float = 0.003
    """A line couples through at most this much gel between the face and the skin."""
    force_threshold_n: float = 0.5

    def coupled(self, lines: ScanLines) -> np.ndarray:
        return lines.gap_m <= self.gel_layer_m

    def centre_gap_m(self, lines: ScanLines) -> float:
        """Gap at the face centre: the smallest over the central tenth of the lines."""
        n = len(lines.gap_m)
        half = max(1, n // 20)
        return float(np.min(lines.gap_m[n // 2 - half : n // 2 + half]))

    def in_contact(self, lines: ScanLines, normal_force_n: float) -> bool:
        gap = self.centre_gap_m(lines)
        touching = gap <= self.touch_tolerance_m
        pressing = normal_force_n >= self.force_threshold_n and gap <= self.gel_layer_m
        return bool(touching or pressing)


def normal_force(wrench: np.ndarray, axis: np.ndarray) -> float:
    """Force of the patient against the probe along the probe axis (N, ≥ 0 when pressing).

    `wrench` is the external wrench at the TCP (FollowerState.wrench): the skin pushes the
    probe back, against TCP z."""
    return float(max(0.0, -np.dot(np.asarray(wrench[:3], float), axis)))
