"""The four LUS exam points: 2nd and 4th intercostal spaces on the mid-clavicular line.

They are named in the rib indices of the model (space i lies between ribs i and i+1), so they
move with each patient: on each side the centre lines of ribs i and i+1 are cut by the
mid-clavicular line (lateral offset from the spine axis), and the point is the skin point on
the spine-axis ray half-way between the two cuts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.anatomy.ribs.rib_projection import ProjectedRib, project_along_spine_rays
from services.anatomy.ribs.skin_surface import SkinSurface
from services.anatomy.ribs.thorax_frame import ThoraxFrame
from services.exam.points import EXAM_SPACES, exam_point_name

NORMAL_RADIUS_M = 0.015
"""Faces within this radius average into the exam point's normal (about 30 triangles)."""


@dataclass
class ExamSite:
    name: str
    side: str
    intercostal_space: int
    position: np.ndarray
    inward_normal: np.ndarray
    face: int
    upper_cut: np.ndarray
    lower_cut: np.ndarray


def mid_clavicular_cut(projected: ProjectedRib, frame: ThoraxFrame) -> np.ndarray:
    """Where the rib's centre line crosses the side's mid-clavicular line."""
    offset = frame.mid_clavicular_offset_m[projected.side]
    lateral = (projected.centre_line - frame.pelvis) @ frame.lateral(projected.side)
    crossing = np.flatnonzero((lateral[:-1] - offset) * (lateral[1:] - offset) <= 0)
    if len(crossing) == 0:
        i = int(np.argmin(np.abs(lateral - offset)))
        return projected.centre_line[i]
    i = int(crossing[0])
    t = (offset - lateral[i]) / (lateral[i + 1] - lateral[i])
    return projected.centre_line[i] + t * (projected.centre_line[i + 1] - projected.centre_line[i])


def mean_face_normal(
    skin: SkinSurface, point: np.ndarray, radius: float = NORMAL_RADIUS_M
) -> np.ndarray:
    centroids = skin.vertices[skin.faces].mean(axis=1)
    near = np.linalg.norm(centroids - point, axis=1) < radius
    normal = (
        skin.face_normals[near].sum(axis=0)
        if near.any()
        else skin.face_normals[np.argmin(np.linalg.norm(centroids - point, axis=1))]
    )
    return normal / np.linalg.norm(normal)


def locate_exam_sites(
    projected: dict[tuple[int, str], ProjectedRib], skin: SkinSurface, frame: ThoraxFrame
) -> list[ExamSite]:
    sites = []
    for side, space in EXAM_SPACES:
        upper = mid_clavicular_cut(projected[(space, side)], frame)
        lower = mid_clavicular_cut(projected[(space + 1, side)], frame)
        middle = 0.5 * (upper + lower)
        point, face = project_along_spine_rays(middle[None], skin, frame)
        outward = mean_face_normal(skin, point[0])
        sites.append(
            ExamSite(
                name=exam_point_name(side, space),
                side=side,
                intercostal_space=space,
                position=point[0],
                inward_normal=-outward,
                face=int(face[0]),
                upper_cut=upper,
                lower_cut=lower,
            )
        )
    return sites
