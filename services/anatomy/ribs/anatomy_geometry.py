"""From a posed skin to fixtures: thorax frame, rib cage, projected ribs, tubes, exam points.

One function serves both patients: the fitted model calls it with the nominal rib layer, a
ground-truth subject with its own `RibVariation`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.anatomy.ribs.exam_points import ExamSite, locate_exam_sites
from services.anatomy.ribs.rib_cage import (
    SIDES,
    RibCage,
    RibCageParameters,
    RibVariation,
    build_rib_cage,
)
from services.anatomy.ribs.rib_direction import rib_direction_field
from services.anatomy.ribs.rib_projection import ProjectedRib, project_rib
from services.anatomy.ribs.rib_tubes import TUBE_LAMBDA, TubeMesh, rib_tube
from services.anatomy.ribs.skin_surface import SkinSurface
from services.anatomy.ribs.thorax_frame import ThoraxFrame, thorax_frame_from_body

TUBE_RIBS: tuple[int, ...] = (1, 2, 3, 4, 5)


@dataclass
class AnatomyGeometry:
    skin: SkinSurface
    frame: ThoraxFrame
    rib_cage: RibCage
    projected: dict[tuple[int, str], ProjectedRib]
    tubes: dict[tuple[int, str], TubeMesh]
    exam_sites: list[ExamSite]
    rib_direction: np.ndarray
    landmark_vertex_ids: dict[str, int]
    trunk_vertex_mask: np.ndarray
    """Vertices of the trunk's faces (not the arms)."""


def build_anatomy_geometry(
    skin_vertices: np.ndarray,
    skin_faces: np.ndarray,
    joints: dict[str, np.ndarray],
    landmark_vertex_ids: dict[str, int],
    rib_parameters: RibCageParameters | None = None,
    rib_variation: RibVariation | None = None,
    tube_lambda: float = TUBE_LAMBDA,
    torso_face_mask: np.ndarray | None = None,
) -> AnatomyGeometry:
    """`torso_face_mask` selects the trunk's faces (no arms) for the rib layer's rays."""
    skin = SkinSurface(skin_vertices, skin_faces)
    trunk = (
        SkinSurface(skin_vertices, np.asarray(skin_faces)[torso_face_mask])
        if torso_face_mask is not None
        else skin
    )
    frame = thorax_frame_from_body(
        joints,
        skin.vertices[landmark_vertex_ids["jugular_notch"]],
        skin.vertices[landmark_vertex_ids["navel"]],
    )
    cage = build_rib_cage(trunk, frame, rib_parameters, rib_variation)
    projected = {
        (index, side): project_rib(cage.rib(index, side), trunk, frame)
        for side in SIDES
        for index in range(1, 7)
    }
    tubes = {key: rib_tube(p, tube_lambda) for key, p in projected.items() if key[0] in TUBE_RIBS}
    sites = locate_exam_sites(projected, trunk, frame)
    if torso_face_mask is not None:
        trunk_to_skin = np.flatnonzero(torso_face_mask)
        for site in sites:
            site.face = int(trunk_to_skin[site.face])
    trunk_vertices = np.zeros(len(skin.vertices), bool)
    trunk_vertices[trunk.faces.ravel()] = True
    centroids = skin.vertices[skin.faces].mean(axis=1)
    field = rib_direction_field(centroids, skin.face_normals, [projected[k] for k in tubes], frame)
    return AnatomyGeometry(
        skin=skin,
        frame=frame,
        rib_cage=cage,
        projected=projected,
        tubes=tubes,
        exam_sites=sites,
        rib_direction=field,
        landmark_vertex_ids=dict(landmark_vertex_ids),
        trunk_vertex_mask=trunk_vertices,
    )
