"""Ribs drawn on the skin: the paper's axial projection along the spine axis.

Each border vertex v of a rib is projected on the skin along the ray from its closest point on
the spine axis through v. The projected superior and inferior borders are fitted with smooth
cubic polynomials of the height along the spine axis as a function of the azimuth around it
(the skin unrolled around the spine axis, so a rib wrapping a quarter of the chest is one
smooth cubic), the curves are put back on the skin along the same rays, and the centre line
is their mean height, on the skin too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.anatomy.ribs.rib_cage import Rib
from services.anatomy.ribs.skin_surface import SkinSurface
from services.anatomy.ribs.thorax_frame import ThoraxFrame

CENTRE_LINE_SPACING_M = 0.003
"""Centre-line sample spacing: fine enough for the tube's chord error along the rib."""
MAX_STEP_FACTOR = 2.5
"""Projected samples farther apart than this many spacings mark the end of the course."""
MAX_TISSUE_ALONG_RAY_M = 0.06
"""A ray that travels further than this from the rib to the skin has left the chest wall (into
the shoulder or the arm in T-pose): the projected course stops before it."""


@dataclass
class ProjectedRib:
    index: int
    side: str
    superior_skin: np.ndarray
    """Raw projected superior border (on the skin)."""
    inferior_skin: np.ndarray
    superior_curve: np.ndarray
    """Cubic fit of the projected superior border, sampled like the centre line."""
    inferior_curve: np.ndarray
    centre_line: np.ndarray
    centre_normals: np.ndarray
    """Unit outward skin normals at the centre-line samples (smoothed along the line)."""
    centre_faces: np.ndarray
    azimuth_deg: np.ndarray
    mean_border_distance_m: float
    """d̄: mean distance from the centre line to the two fitted border curves."""


def project_along_spine_rays(
    points: np.ndarray, skin: SkinSurface, frame: ThoraxFrame, allow_miss: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Skin points hit by the rays from the spine axis through `points`, and their faces
    (NaN points and face −1 for missed rays when `allow_miss`)."""
    origins = frame.closest_axis_point(points)
    directions = points - origins
    directions /= np.maximum(np.linalg.norm(directions, axis=1, keepdims=True), 1e-12)
    distance, face = skin.cast(origins, directions)
    if not np.isfinite(distance).all() and not allow_miss:
        raise ValueError("a spine-axis ray missed the skin")
    return origins + distance[:, None] * directions, face


def _cylindrical(points: np.ndarray, frame: ThoraxFrame, side: str) -> tuple[np.ndarray, ...]:
    rel = points - frame.pelvis
    height = rel @ frame.up
    azimuth = np.degrees(np.arctan2(rel @ frame.lateral(side), rel @ frame.anterior))
    radius = np.hypot(rel @ frame.lateral(side), rel @ frame.anterior)
    return azimuth, height, radius


def _from_cylindrical(
    azimuth_deg: np.ndarray, height: np.ndarray, radius: np.ndarray, frame: ThoraxFrame, side: str
) -> np.ndarray:
    return frame.axis_point(height) + radius[:, None] * frame.radial_direction(
        np.radians(azimuth_deg), side
    )


def _smooth_normals(normals: np.ndarray, window: int = 7) -> np.ndarray:
    kernel = np.ones(window) / window
    padded = np.pad(normals, ((window // 2, window // 2), (0, 0)), mode="edge")
    smooth = np.stack([np.convolve(padded[:, i], kernel, mode="valid") for i in range(3)], axis=1)
    return smooth / np.linalg.norm(smooth, axis=1, keepdims=True)


def project_rib(
    rib: Rib,
    skin: SkinSurface,
    frame: ThoraxFrame,
    max_azimuth_deg: float = 85.0,
) -> ProjectedRib:
    """Project the anterior and lateral course of `rib` (up to `max_azimuth_deg`) on the skin."""
    keep = rib.azimuth_deg <= max_azimuth_deg
    superior, _ = project_along_spine_rays(rib.superior[keep], skin, frame, allow_miss=True)
    inferior, _ = project_along_spine_rays(rib.inferior[keep], skin, frame, allow_miss=True)
    depth = np.maximum(
        np.linalg.norm(superior - rib.superior[keep], axis=1),
        np.linalg.norm(inferior - rib.inferior[keep], axis=1),
    )
    too_deep = np.flatnonzero(~(depth <= MAX_TISSUE_ALONG_RAY_M))
    end = int(too_deep[0]) if len(too_deep) else len(depth)
    superior, inferior = superior[:end], inferior[:end]
    if end < 6:
        raise ValueError(f"rib {rib.index} {rib.side}: too few samples to project")
    fits = []
    for border in (superior, inferior):
        az, height, _radius = _cylindrical(border, frame, rib.side)
        fits.append((np.polyfit(az, height, 3), az.min(), az.max()))
    az_start = max(fits[0][1], fits[1][1])
    az_end = min(fits[0][2], fits[1][2])
    radius_guess = float(np.mean(_cylindrical(superior, frame, rib.side)[2]))
    arc = np.radians(az_end - az_start) * radius_guess
    n = max(int(np.ceil(arc / CENTRE_LINE_SPACING_M)) + 1, 8)
    azimuth = np.linspace(az_start, az_end, n)
    curves = [
        project_along_spine_rays(
            _from_cylindrical(azimuth, np.polyval(h, azimuth), np.full(n, 0.05), frame, rib.side),
            skin,
            frame,
            allow_miss=True,
        )[0]
        for h, _, _ in fits
    ]
    centre_height = 0.5 * (np.polyval(fits[0][0], azimuth) + np.polyval(fits[1][0], azimuth))
    guess = _from_cylindrical(azimuth, centre_height, np.full(n, 0.05), frame, rib.side)
    centre, faces = project_along_spine_rays(guess, skin, frame, allow_miss=True)
    # the fitted curve must not leave the chest wall where the raw borders did not go
    border_radius = max(
        _cylindrical(superior, frame, rib.side)[2].max(),
        _cylindrical(inferior, frame, rib.side)[2].max(),
    )
    outside = np.flatnonzero(
        ~(_cylindrical(centre, frame, rib.side)[2] <= border_radius + 0.01)
        | ~np.isfinite(curves[0]).all(axis=1)
        | ~np.isfinite(curves[1]).all(axis=1)
    )
    end = int(outside[0]) if len(outside) else n
    # A ray grazing the skin where the chest wall turns into the shoulder lands far from the
    # previous one: the course ends before such a jump (the sweep's chord error needs the
    # samples about CENTRE_LINE_SPACING_M apart).
    steps = np.linalg.norm(np.diff(centre[:end], axis=0), axis=1)
    jumps = np.flatnonzero(~(steps <= MAX_STEP_FACTOR * CENTRE_LINE_SPACING_M))
    if len(jumps):
        end = int(jumps[0]) + 1
    if end < 4:
        raise ValueError(f"rib {rib.index} {rib.side}: projected course leaves the chest")
    centre, faces, azimuth = centre[:end], faces[:end], azimuth[:end]
    curves = [curve[:end] for curve in curves]
    normals = _smooth_normals(skin.face_normals[faces])
    d_sup = _distance_to_polyline(centre, curves[0])
    d_inf = _distance_to_polyline(centre, curves[1])
    return ProjectedRib(
        index=rib.index,
        side=rib.side,
        superior_skin=superior,
        inferior_skin=inferior,
        superior_curve=curves[0],
        inferior_curve=curves[1],
        centre_line=centre,
        centre_normals=normals,
        centre_faces=faces,
        azimuth_deg=azimuth,
        mean_border_distance_m=float(0.5 * (d_sup.mean() + d_inf.mean())),
    )


def _distance_to_polyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance from each point to the closest segment of `polyline`."""
    a = polyline[:-1]
    ab = polyline[1:] - a
    ap = points[:, None, :] - a[None]
    t = np.clip((ap * ab[None]).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-18)[None], 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=-1).min(axis=1)


def distance_to_polyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    return _distance_to_polyline(np.asarray(points, float), np.asarray(polyline, float))
