"""Ground-truth subjects for simulation and tests: an Anny phenotype plus its own rib cage.

A subject is drawn like the paper's expert-study cohort (adult males, stature 1.75 ± 0.08 m,
mass 81 ± 14 kg), with a small random deviation from the T-pose and a placement in front of
the robot (conventions in `patient_placement.py`), plus the per-subject rib variation of the
design (`RibVariation`), independent of the skin. Anny's volume-based mass runs low for
muscular adults, so the cohort mass is mapped to Anny's weight phenotype by its z-score
(the sampled figure is kept as the subject's nominal mass). Its meshes are written for the
follower's scene and the ultrasound image; the fit never reads them.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import open3d as o3d
import torch

from services.anatomy.capture.patient_placement import CHEST_X_M, FLOOR_Z_M
from services.anatomy.fit.anny_body_model import REFERENCE_MALE_SHAPE, AnnyBodyModel
from services.anatomy.fit.body_model import BodyParameters
from services.anatomy.ribs.anatomy_geometry import AnatomyGeometry, build_anatomy_geometry
from services.anatomy.ribs.anthropometry import anthropometric_measurements
from services.anatomy.ribs.rib_cage import RibVariation
from services.anatomy.ribs.rib_tubes import sweep_elliptic_tube
from services.anatomy.synthetic.subject_folder import GROUND_TRUTH

COHORT_STATURE_M = (1.75, 0.08)
COHORT_MASS_KG = (81.0, 14.0)
RIB_THICKNESS_M = 0.007
STERNUM_THICKNESS_M = 0.012


@dataclass
class SubjectSpec:
    subject_id: str
    seed: int
    stature_m: float
    mass_kg: float
    shape: list[float]
    pose: list[list[float]]
    yaw_rad: float
    chest_x_m: float
    lateral_offset_m: float
    rib_variation: dict


@dataclass
class GroundTruthSubject:
    spec: SubjectSpec
    parameters: BodyParameters
    skin_vertices: np.ndarray
    skin_faces: np.ndarray
    joints: dict[str, np.ndarray]
    geometry: AnatomyGeometry
    measurements: dict[str, float]


def _solve_height_phenotype(model: AnnyBodyModel, shape: list[float], stature: float) -> float:
    """Bisection on Anny's height phenotype for a target stature."""
    lo, hi = 0.0, 1.0
    for _ in range(18):
        mid = 0.5 * (lo + hi)
        trial = list(shape)
        trial[4] = mid
        params = model.default_parameters()
        params.shape = torch.tensor(trial, dtype=model.dtype)
        if model.stature_m(params) < stature:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def sample_subject_spec(model: AnnyBodyModel, subject_id: str, seed: int) -> SubjectSpec:
    rng = np.random.default_rng(seed)
    stature = float(np.clip(rng.normal(*COHORT_STATURE_M), 1.58, 1.95))
    mass = float(np.clip(rng.normal(*COHORT_MASS_KG), 55.0, 125.0))
    z_mass = (mass - COHORT_MASS_KG[0]) / COHORT_MASS_KG[1]
    shape = list(REFERENCE_MALE_SHAPE)
    shape[0] = float(rng.uniform(0.0, 0.08))  # male
    shape[1] = float(rng.uniform(0.64, 0.8))  # adult
    shape[2] = float(np.clip(0.5 + 0.12 * z_mass + rng.normal(0, 0.12), 0.05, 0.95))
    shape[3] = float(np.clip(0.5 + 0.3 * z_mass, 0.05, 0.95))
    shape[5] = float(rng.uniform(0.35, 0.65))
    shape[4] = _solve_height_phenotype(model, shape, stature)
    n_bones = len(model.pose_bone_labels)
    pose = rng.normal(0.0, 0.03, (n_bones, 3))
    for i, bone in enumerate(model.pose_bone_labels):
        if bone.startswith(("upperarm", "shoulder")):
            pose[i] = rng.normal(0.0, 0.07, 3)
    return SubjectSpec(
        subject_id=subject_id,
        seed=seed,
        stature_m=stature,
        mass_kg=mass,
        shape=shape,
        pose=pose.tolist(),
        yaw_rad=float(rng.normal(0.0, np.radians(3.0))),
        chest_x_m=float(CHEST_X_M + rng.uniform(-0.02, 0.05)),
        lateral_offset_m=float(rng.uniform(-0.03, 0.03)),
        rib_variation=RibVariation.sample(rng).as_dict(),
    )


def _torch_params(
    model: AnnyBodyModel, spec: SubjectSpec, translation: np.ndarray
) -> BodyParameters:
    return BodyParameters(
        translation=torch.tensor(translation, dtype=model.dtype),
        global_rotation=torch.tensor([0.0, 0.0, spec.yaw_rad], dtype=model.dtype),
        pose=torch.tensor(spec.pose, dtype=model.dtype),
        shape=torch.tensor(spec.shape, dtype=model.dtype),
    )


def realise_subject(model: AnnyBodyModel, spec: SubjectSpec) -> GroundTruthSubject:
    """Pose, place (feet on the floor, chest at `chest_x_m`) and build the subject's anatomy."""
    params = _torch_params(model, spec, np.zeros(3))
    with torch.no_grad():
        out = model.forward(params)
    v = out.vertices.double().numpy()
    ids = model.landmark_vertex_ids
    chest_x = 0.5 * (v[ids["nipple.left"], 0] + v[ids["nipple.right"], 0])
    shift = np.array(
        [
            spec.chest_x_m - chest_x,
            spec.lateral_offset_m - v[ids["navel"], 1],
            FLOOR_Z_M - v[:, 2].min(),
        ]
    )
    params = _torch_params(model, spec, shift)
    with torch.no_grad():
        out = model.forward(params)
    vertices = out.vertices.double().numpy()
    joints = {k: j.double().numpy() for k, j in out.joints.items()}
    variation = RibVariation(
        **{k: tuple(v) if isinstance(v, list) else v for k, v in spec.rib_variation.items()}
    )
    geometry = build_anatomy_geometry(
        vertices,
        model.faces,
        joints,
        ids,
        rib_variation=variation,
        torso_face_mask=model.torso_face_mask,
    )
    return GroundTruthSubject(
        spec=spec,
        parameters=params,
        skin_vertices=vertices,
        skin_faces=model.faces,
        joints=joints,
        geometry=geometry,
        measurements=anthropometric_measurements(vertices, ids),
    )


def sample_subject(model: AnnyBodyModel, subject_id: str, seed: int) -> GroundTruthSubject:
    return realise_subject(model, sample_subject_spec(model, subject_id, seed))


def rib_solids(subject: GroundTruthSubject) -> tuple[np.ndarray, np.ndarray]:
    """All ribs (bone + cartilage), both sides, and the sternum as one closed mesh."""
    parts = []
    cage = subject.geometry.rib_cage
    for rib in cage.ribs.values():
        parts.append(
            sweep_elliptic_tube(rib.centre, rib.outward, RIB_THICKNESS_M, rib.height_m, 0.0005)
        )
    anterior = np.tile(cage.frame.anterior, (len(cage.sternum), 1))
    parts.append(
        sweep_elliptic_tube(
            cage.sternum, anterior, STERNUM_THICKNESS_M, 2 * cage.sternum_half_width_m
        )
    )
    vertices, faces, offset = [], [], 0
    for part in parts:
        vertices.append(part.vertices)
        faces.append(part.faces + offset)
        offset += len(part.vertices)
    return np.vstack(vertices), np.vstack(faces)


def _write_mesh(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    mesh = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(vertices), o3d.utility.Vector3iVector(faces.astype(np.int32))
    )
    mesh.compute_vertex_normals()
    o3d.io.write_triangle_mesh(str(path), mesh)


def write_subject(subject: GroundTruthSubject, out_dir: Path) -> Path:
    """Ground truth for the follower's scene and the ultrasound image (never for the fit).

    Writes skin.obj/.ply, ribs.obj/.ply (ribs 1–12 + sternum, closed meshes), subject.json
    (spec, measurements, frame) and anatomy.npz (rib curves, projected centre lines, tubes'
    centre lines, exam points) under out_dir/ground_truth/.
    """
    folder = Path(out_dir) / GROUND_TRUTH
    folder.mkdir(parents=True, exist_ok=True)
    rib_v, rib_f = rib_solids(subject)
    for suffix in ("obj", "ply"):
        _write_mesh(folder / f"skin.{suffix}", subject.skin_vertices, subject.skin_faces)
        _write_mesh(folder / f"ribs.{suffix}", rib_v, rib_f)
    geometry = subject.geometry
    arrays: dict[str, np.ndarray] = {
        "skin_vertices": subject.skin_vertices.astype(np.float32),
        "skin_faces": subject.skin_faces.astype(np.int32),
        "sternum": geometry.rib_cage.sternum,
    }
    for (index, side), rib in geometry.rib_cage.ribs.items():
        arrays[f"rib_{side}_{index}_centre"] = rib.centre
        arrays[f"rib_{side}_{index}_superior"] = rib.superior
        arrays[f"rib_{side}_{index}_inferior"] = rib.inferior
        arrays[f"rib_{side}_{index}_outward"] = rib.outward
        arrays[f"rib_{side}_{index}_cartilage"] = rib.cartilage
    for (index, side), projected in geometry.projected.items():
        arrays[f"skin_rib_{side}_{index}_centre_line"] = projected.centre_line
    for site in geometry.exam_sites:
        arrays[f"exam_{site.name}_position"] = site.position
        arrays[f"exam_{site.name}_inward_normal"] = site.inward_normal
    np.savez_compressed(folder / "anatomy.npz", **arrays)
    info = {
        "frame_id": "robot_base",
        "spec": asdict(subject.spec),
        "measurements": subject.measurements,
        "thorax_frame": geometry.frame.as_dict(),
        "rib_heights_m": {f"{s}_{i}": r.height_m for (i, s), r in geometry.rib_cage.ribs.items()},
        "tissue_offset_m": geometry.rib_cage.variation.tissue_offset_m,
    }
    (folder / "subject.json").write_text(json.dumps(info, indent=2))
    return folder


def load_subject_spec(path: Path) -> SubjectSpec:
    data = json.loads(Path(path).read_text())
    return SubjectSpec(**data["spec"])
