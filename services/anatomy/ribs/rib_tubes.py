"""Watertight elliptical tubes swept along the rib centre lines: the fixtures' forbidden regions.

As the design defines them: with d̄ the mean distance from the centre line to the two projected
border curves, the full major axis is λ d̄ along the skin normal and the full minor axis 2/3 of
it, across the rib along the skin; λ = 3. The ring count is the smallest that keeps the chord
error of the tessellation (distance of the true ellipse from its polygon) within the bound.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from services.anatomy.ribs.rib_projection import ProjectedRib

TUBE_LAMBDA = 3.0
MINOR_OVER_MAJOR = 2.0 / 3.0
MAX_CHORD_ERROR_M = 0.0005


@dataclass
class TubeMesh:
    vertices: np.ndarray
    faces: np.ndarray
    centre_line: np.ndarray
    major_axis_m: float
    minor_axis_m: float
    segments_around: int
    chord_error_m: float


def ellipse_chord_error(semi_major: float, semi_minor: float, segments: int) -> float:
    """Largest distance between the ellipse and its polygon of `segments` equal-angle chords."""
    theta = np.linspace(0.0, 2 * np.pi, segments + 1)
    fine = np.linspace(0.0, 1.0, 33)[1:-1]
    worst = 0.0
    for t0, t1 in itertools.pairwise(theta):
        p0 = np.array([semi_major * np.cos(t0), semi_minor * np.sin(t0)])
        p1 = np.array([semi_major * np.cos(t1), semi_minor * np.sin(t1)])
        ts = t0 + fine * (t1 - t0)
        arc = np.stack([semi_major * np.cos(ts), semi_minor * np.sin(ts)], axis=1)
        chord = p1 - p0
        cross = np.abs(chord[0] * (arc[:, 1] - p0[1]) - chord[1] * (arc[:, 0] - p0[0]))
        worst = max(worst, float(cross.max() / np.linalg.norm(chord)))
    return worst


def segments_for_chord_error(semi_major: float, semi_minor: float, bound: float) -> int:
    segments = 8
    while ellipse_chord_error(semi_major, semi_minor, segments) > bound:
        segments += 4
    return segments


def sweep_elliptic_tube(
    centre: np.ndarray,
    normal_hint: np.ndarray,
    major_full_m: float,
    minor_full_m: float,
    max_chord_error_m: float = MAX_CHORD_ERROR_M,
) -> TubeMesh:
    """A closed tube: rings of an ellipse (major along the hint, minor across), capped."""
    centre = np.asarray(centre, dtype=float)
    tangent = np.gradient(centre, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = normal_hint - (normal_hint * tangent).sum(1, keepdims=True) * tangent
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    binormal = np.cross(tangent, normal)
    a, b = 0.5 * major_full_m, 0.5 * minor_full_m
    m = segments_for_chord_error(a, b, max_chord_error_m)
    theta = np.linspace(0.0, 2 * np.pi, m, endpoint=False)
    rings = (
        centre[:, None, :]
        + a * np.cos(theta)[None, :, None] * normal[:, None, :]
        + b * np.sin(theta)[None, :, None] * binormal[:, None, :]
    )
    n = len(centre)
    vertices = np.vstack([rings.reshape(-1, 3), centre[0], centre[-1]])
    i, j = np.meshgrid(np.arange(n - 1), np.arange(m), indexing="ij")
    j1 = (j + 1) % m
    v00, v01, v10, v11 = i * m + j, i * m + j1, (i + 1) * m + j, (i + 1) * m + j1
    side = np.concatenate(
        [np.stack([v00, v01, v11], -1).reshape(-1, 3), np.stack([v00, v11, v10], -1).reshape(-1, 3)]
    )
    start, end = n * m, n * m + 1
    ring = np.arange(m)
    cap_start = np.stack([np.full(m, start), (ring + 1) % m, ring], axis=1)
    cap_end = np.stack([np.full(m, end), (n - 1) * m + ring, (n - 1) * m + (ring + 1) % m], axis=1)
    faces = np.vstack([side, cap_start, cap_end]).astype(np.int32)
    return TubeMesh(
        vertices=vertices,
        faces=faces,
        centre_line=centre,
        major_axis_m=major_full_m,
        minor_axis_m=minor_full_m,
        segments_around=m,
        chord_error_m=ellipse_chord_error(a, b, m),
    )


def rib_tube(projected: ProjectedRib, lam: float = TUBE_LAMBDA) -> TubeMesh:
    """The design's tube for one projected rib."""
    major = lam * projected.mean_border_distance_m
    return sweep_elliptic_tube(
        projected.centre_line, projected.centre_normals, major, MINOR_OVER_MAJOR * major
    )
