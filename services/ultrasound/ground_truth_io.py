"""Reading a subject's ground truth (`pleura anatomy synth` layout) into a GroundTruthScene.

Files used, under DIR/ground_truth/ (or DIR itself): `anatomy.npz` for the skin
(`skin_vertices`, `skin_faces`, the same triangles the follower's height field is made of) and
the rib curves (`rib_{side}_{index}_centre|outward`), `ribs.ply` for the closed rib solids
(ribs 1–12 with their cartilage, and the sternum). The pleura is lofted from the rib curves
(`scene_from_ribs`).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from services.anatomy.synthetic import subject_folder
from services.ultrasound.ground_truth_scene import GroundTruthScene, scene_from_ribs

_RIB_KEY = re.compile(r"^rib_(left|right)_(\d+)_centre$")


def ground_truth_folder(path: Path) -> Path:
    """DIR/ground_truth when it exists, else DIR (must hold anatomy.npz and ribs.ply)."""
    folder = subject_folder.ground_truth_folder(path)
    for name in ("anatomy.npz", "ribs.ply"):
        if not (folder / name).is_file():
            raise FileNotFoundError(f"{folder}: no {name} (expected an `anatomy synth` folder)")
    return folder


def read_mesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    import open3d as o3d

    mesh = o3d.io.read_triangle_mesh(str(path))
    vertices, faces = np.asarray(mesh.vertices, float), np.asarray(mesh.triangles, np.int32)
    if len(faces) == 0:
        raise ValueError(f"{path}: no triangles")
    return vertices, faces


def rib_curves(data) -> dict[tuple[str, int], tuple[np.ndarray, np.ndarray]]:
    """(side, index) → (centre, outward) of every rib in an anatomy.npz."""
    ribs = {}
    for key in data.files:
        found = _RIB_KEY.match(key)
        if found:
            side, index = found.group(1), int(found.group(2))
            ribs[(side, index)] = (
                np.asarray(data[key], float),
                np.asarray(data[f"rib_{side}_{index}_outward"], float),
            )
    return ribs


def load_ground_truth(path: Path) -> GroundTruthScene:
    """The GroundTruthScene of a subject folder."""
    folder = ground_truth_folder(path)
    with np.load(folder / "anatomy.npz") as data:
        skin = (np.asarray(data["skin_vertices"], float), np.asarray(data["skin_faces"], np.int32))
        curves = rib_curves(data)
    if not curves:
        raise ValueError(f"{folder / 'anatomy.npz'}: no rib curves")
    name = folder.parent.name if folder.name == subject_folder.GROUND_TRUTH else folder.name
    return scene_from_ribs(skin, read_mesh(folder / "ribs.ply"), curves, name=name)
