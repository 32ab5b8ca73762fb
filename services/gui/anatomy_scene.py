"""The fitted AnatomyModel as scene meshes: semi-transparent skin, salmon rib tubes, points.

Only the fitted model is drawn (never the simulation's ground truth): the operator sees what
the fixtures use, with its real fit error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas import AnatomyModel
from services.gui import colours

SKIN_OPACITY = 0.4


@dataclass(frozen=True)
class MeshNode:
    name: str
    vertices: np.ndarray
    faces: np.ndarray
    colour: tuple[int, int, int]
    opacity: float = 1.0


@dataclass(frozen=True)
class PointNode:
    name: str
    label: str
    position: tuple[float, float, float]
    normal: tuple[float, float, float]


def skin_mesh(model: AnatomyModel) -> MeshNode:
    return MeshNode(
        "/anatomy/skin",
        np.asarray(model.skin_vertices, np.float32),
        np.asarray(model.skin_faces, np.int32),
        colours.SKIN,
        SKIN_OPACITY,
    )


def tube_meshes(model: AnatomyModel) -> list[MeshNode]:
    return [
        MeshNode(
            f"/anatomy/ribs/{tube.side}_{tube.rib}",
            np.asarray(tube.vertices, np.float32),
            np.asarray(tube.faces, np.int32),
            colours.RIB_TUBE,
        )
        for tube in model.tubes
    ]


def exam_points(model: AnatomyModel) -> list[PointNode]:
    return [
        PointNode(f"/anatomy/points/{p.name}", p.name, tuple(p.position), tuple(p.normal))
        for p in model.exam_points
    ]


def anatomy_nodes(model: AnatomyModel) -> tuple[list[MeshNode], list[PointNode]]:
    return [skin_mesh(model), *tube_meshes(model)], exam_points(model)
