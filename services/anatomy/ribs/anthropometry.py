"""The anthropometric checks the paper validates: nipple distance (ND), right and left nipple
to belly button (NRBB, NLBB), as straight-line distances between fixed skin landmarks."""

from __future__ import annotations

import numpy as np


def anthropometric_measurements(
    skin_vertices: np.ndarray, landmark_vertex_ids: dict[str, int]
) -> dict[str, float]:
    right = skin_vertices[landmark_vertex_ids["nipple.right"]]
    left = skin_vertices[landmark_vertex_ids["nipple.left"]]
    navel = skin_vertices[landmark_vertex_ids["navel"]]
    return {
        "nd_m": float(np.linalg.norm(right - left)),
        "nrbb_m": float(np.linalg.norm(right - navel)),
        "nlbb_m": float(np.linalg.norm(left - navel)),
    }
