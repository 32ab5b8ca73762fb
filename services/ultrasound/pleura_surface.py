"""The parietal pleura as a surface lofted between neighbouring ribs.

The pleura lines the inside of the rib cage, so in an image it lies just below the rib level:
between two ribs it is the bright line seen through the intercostal space, under a rib it is
hidden in the rib's shadow. The ground truth has no pleura mesh, so it is built from the rib
curves: each rib's centre line moved inward (against its outward direction) to a little below
the rib's deep face, then joined to the next rib of the same side by a strip of triangles.
Each sample of the upper rib is paired with the nearest sample of the lower one (the ribs run
nearly parallel, so that is across the intercostal space), so the loft needs no thorax frame.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping

import numpy as np

PLEURA_BELOW_RIB_M = 0.0015
"""Depth of the pleura below the deep (inner) face of the ribs: the endothoracic fascia and
the parietal pleura together are one to two millimetres."""

RibCurve = tuple[np.ndarray, np.ndarray]
"""(centre (N, 3), unit outward direction (N, 3)) of one rib."""


def pleura_curve(centre: np.ndarray, outward: np.ndarray, depth_m: float) -> np.ndarray:
    """The pleura under one rib: its centre line moved `depth_m` inward."""
    return np.asarray(centre, float) - depth_m * np.asarray(outward, float)


LOFT_STEP_M = 0.002
"""Spacing of the strip's rungs along the upper rib."""


def _arclength(curve: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(curve, axis=0), axis=1))])


def _at(curve: np.ndarray, s: np.ndarray, where: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(where, s, curve[:, k]) for k in range(3)], axis=1)


def _longest_run(mask: np.ndarray) -> tuple[int, int] | None:
    """First and last index of the longest run of True, or None."""
    best, start = None, None
    for i, m in enumerate(np.append(mask, False)):
        if m and start is None:
            start = i
        elif not m and start is not None:
            if best is None or i - start > best[1] - best[0] + 1:
                best = (start, i - 1)
            start = None
    return best


def loft_between(upper: np.ndarray, lower: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A strip of triangles joining two pleura curves where they run side by side.

    Each upper sample is paired with its nearest lower sample; one whose nearest is an end of
    the lower curve lies past that end (one rib runs on beyond its neighbour). Over the longest
    paired stretch, arclength on the upper curve maps linearly to arclength on the lower one,
    and rungs every `LOFT_STEP_M` make a ruled surface (smooth: no fans where the pairing
    skips samples). Returns (vertices, faces); empty arrays where nothing pairs.
    """
    upper, lower = np.asarray(upper, float), np.asarray(lower, float)
    distance = np.linalg.norm(upper[:, None, :] - lower[None, :, :], axis=2)
    nearest = np.argmin(distance, axis=1)
    if nearest[-1] < nearest[0]:  # sampled the other way round
        lower, distance = lower[::-1], distance[:, ::-1]
        nearest = np.argmin(distance, axis=1)
    run = _longest_run((nearest > 0) & (nearest < len(lower) - 1))
    empty = np.zeros((0, 3)), np.zeros((0, 3), np.int32)
    if run is None or run[1] == run[0]:
        return empty
    s_up, s_low = _arclength(upper), _arclength(lower)
    a0, a1 = s_up[run[0]], s_up[run[1]]
    b0, b1 = s_low[nearest[run[0]]], s_low[nearest[run[1]]]
    if b1 <= b0:
        return empty
    rungs = max(2, int(np.ceil((a1 - a0) / LOFT_STEP_M)) + 1)
    t = np.linspace(0.0, 1.0, rungs)
    top = _at(upper, s_up, a0 + t * (a1 - a0))
    bottom = _at(lower, s_low, b0 + t * (b1 - b0))
    vertices = np.vstack([top, bottom])
    i = np.arange(rungs - 1)
    faces = np.concatenate(
        [np.stack([i, i + 1, rungs + i], 1), np.stack([i + 1, rungs + i + 1, rungs + i], 1)]
    )
    return vertices, faces.astype(np.int32)


def pleura_mesh(
    ribs: Mapping[tuple[str, int], RibCurve], depth_below_centre_m: Mapping[tuple[str, int], float]
) -> tuple[np.ndarray, np.ndarray]:
    """One triangle mesh of the pleura of both sides, from ribs keyed by (side, index).

    `depth_below_centre_m[key]`: how far below its centre line the pleura runs under that rib
    (half the rib's thickness plus `PLEURA_BELOW_RIB_M`).
    """
    vertices, faces, offset = [], [], 0
    for side in sorted({side for side, _ in ribs}):
        indices = sorted(index for s, index in ribs if s == side)
        for k, k_next in itertools.pairwise(indices):
            if k_next != k + 1:
                continue
            (c0, o0), (c1, o1) = ribs[(side, k)], ribs[(side, k_next)]
            p0 = pleura_curve(c0, o0, depth_below_centre_m[(side, k)])
            p1 = pleura_curve(c1, o1, depth_below_centre_m[(side, k_next)])
            v, f = loft_between(p0, p1)
            if len(f):
                vertices.append(v)
                faces.append(f + offset)
                offset += len(v)
    if not faces:
        raise ValueError("no two neighbouring ribs overlap: no pleura to build")
    return np.vstack(vertices), np.vstack(faces)
