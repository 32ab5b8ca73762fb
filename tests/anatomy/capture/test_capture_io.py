"""On-disk captures: a capture folder reads back what was written."""

from __future__ import annotations

import numpy as np

from services.anatomy.capture.capture_io import load_captures, save_captures


def test_capture_folder_round_trip(capture, tmp_path):
    for depth_format, tolerance in (("png", 6e-4), ("npy", 1e-7)):
        folder = save_captures(tmp_path / depth_format, capture.captures, depth_format)
        loaded = load_captures(folder)
        for a, b in zip(capture.captures, loaded, strict=True):
            assert a.camera_id == b.camera_id
            assert np.array_equal(a.colour, b.colour)
            valid = np.isfinite(a.depth_m)
            assert np.array_equal(valid, np.isfinite(b.depth_m))
            assert np.abs(a.depth_m[valid] - b.depth_m[valid]).max() <= tolerance
            assert np.allclose(a.extrinsics, b.extrinsics) and np.allclose(
                a.intrinsics, b.intrinsics
            )
