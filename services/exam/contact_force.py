"""Peaks of a contact force series at 1 kHz: the impact peak and the quasi-static one.

A stiff contact (the probe meeting a rib) shows single-cycle spikes of several times the
force the controller holds; what the patient is pressed with is the force held over tens of
milliseconds. The follower's force limit (10 N per axis) is judged on the quasi-static
force, the mean over a 50 ms window; impact peaks are reported beside it. Pure: arrays in,
floats out.
"""

from __future__ import annotations

import numpy as np

QUASI_STATIC_WINDOW = 50
"""Samples (ms at 1 kHz) the quasi-static force is averaged over."""


def impact_peak(force: np.ndarray) -> float:
    """The largest |F| on any axis of an (n, 3) force series (0 for an empty one)."""
    f = np.abs(np.asarray(force, float).reshape(-1, 3))
    return float(f.max()) if f.size else 0.0


def quasi_static_peak(force: np.ndarray, window: int = QUASI_STATIC_WINDOW) -> float:
    """The largest mean |F| on any axis over `window` consecutive samples (over all of them
    when the series is shorter)."""
    f = np.abs(np.asarray(force, float).reshape(-1, 3))
    if not f.size:
        return 0.0
    if len(f) <= window:
        return float(f.mean(axis=0).max())
    kernel = np.ones(window) / window
    return max(float(np.convolve(f[:, i], kernel, "valid").max()) for i in range(3))
