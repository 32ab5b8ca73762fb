"""Anny (NAVER, Apache-2.0 code, CC0 MakeHuman assets) behind the `BodyModel` interface.

Anny's own frame: z up, the body faces −y, the patient's left is +x, the root bone at the
pelvis. `CANONICAL_ROTATION` turns that into the robot base frame convention of
`patient_placement.py` (patient faces −x, patient's left is −y). The rest pose is Anny's A-pose;
`T_POSE` lifts the arms to horizontal and straightens the elbows, because the paper acquires
its patients in T-pose. Construction is slow the first time (Anny builds its cache in
~/.cache/anny, about a minute or more); `load_anny_body_model()` shares one model per process.
"""

from __future__ import annotations

import functools
import threading

import numpy as np
import torch

from services.anatomy.fit.body_model import BodyOutput, BodyParameters
from services.geometry.so3_torch import exp_torch, rotation_between

POSE_BONES: tuple[str, ...] = (
    "spine04",
    "spine03",
    "spine02",
    "spine01",
    "neck01",
    "clavicle.R",
    "clavicle.L",
    "shoulder01.R",
    "shoulder01.L",
    "upperarm01.R",
    "upperarm01.L",
    "lowerarm01.R",
    "lowerarm01.L",
    "upperleg01.R",
    "upperleg01.L",
)
"""Bones refined by the pose stage: the ones that matter for a standing T-pose."""

JOINTS_REPORTED: tuple[str, ...] = (
    "root",
    "spine05",
    "spine04",
    "spine03",
    "spine02",
    "spine01",
    "neck01",
    "head",
    "clavicle.R",
    "clavicle.L",
    "shoulder01.R",
    "shoulder01.L",
    "upperarm01.R",
    "upperarm01.L",
    "lowerarm01.R",
    "lowerarm01.L",
    "wrist.R",
    "wrist.L",
)

ARM_BONE_PREFIXES: tuple[str, ...] = ("upperarm", "lowerarm", "wrist", "finger", "metacarpal")

SHAPE_LABELS: tuple[str, ...] = ("gender", "age", "muscle", "weight", "height", "proportions")
REFERENCE_MALE_SHAPE: tuple[float, ...] = (0.0, 0.7, 0.5, 0.5, 0.36, 0.5)
"""An adult male of about 1.75 m (Anny: gender 0 = male, age 2/3 = "young" adult)."""

CANONICAL_ROTATION = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
"""Anny → robot base: −90° about z, so Anny's front (−y) becomes −x and its left (+x) −y."""

PIVOT_ANNY = np.array([0.0, 0.0, 0.30])
"""Rotation pivot in Anny's frame (mid-chest above the pelvis): better conditioned than the
root for the rotation stages, and the translation parameter is where this point lands."""

NIPPLE_BELOW_JUGULAR_M = 0.135
"""Male nipple over the 4th intercostal space: about 13.5 cm below the jugular notch (1.75 m)."""

_LOAD_LOCK = threading.Lock()


class AnnyBodyModel:
    """Anny with T-pose, pose refinement of `POSE_BONES`, phenotype shape, rigid placement."""

    name = "anny"

    def __init__(self, dtype: torch.dtype = torch.float32) -> None:
        import anny

        self.dtype = dtype
        self._anny = anny.Anny(skinning_method="lbs").to(dtype)
        self._anny.eval()
        self._anthropometry = anny.Anthropometry(self._anny)
        self.bone_labels: list[str] = list(self._anny.bone_labels)
        assert list(self._anny.phenotype_labels) == list(SHAPE_LABELS)
        self.shape_labels = list(SHAPE_LABELS)
        self.pose_bone_labels = list(POSE_BONES)
        self._pose_index = torch.tensor([self.bone_labels.index(b) for b in POSE_BONES])
        self._joint_index = torch.tensor([self.bone_labels.index(b) for b in JOINTS_REPORTED])
        self.faces = self._anny.get_triangular_faces().cpu().numpy().astype(np.int32)
        self._canonical = torch.as_tensor(CANONICAL_ROTATION, dtype=dtype)
        self._pivot = torch.as_tensor(PIVOT_ANNY, dtype=dtype)
        self._t_pose = self._solve_t_pose()
        self.landmark_vertex_ids = self._find_landmarks()
        self.torso_face_mask = self._torso_faces()

    # ---- parameters ----------------------------------------------------------------------
    def default_parameters(self) -> BodyParameters:
        return BodyParameters(
            translation=torch.zeros(3, dtype=self.dtype),
            global_rotation=torch.zeros(3, dtype=self.dtype),
            pose=torch.zeros(len(POSE_BONES), 3, dtype=self.dtype),
            shape=torch.tensor(REFERENCE_MALE_SHAPE, dtype=self.dtype),
        )

    # ---- forward -------------------------------------------------------------------------
    def _bone_deltas(self, pose: torch.Tensor | None) -> torch.Tensor:
        deltas = self._t_pose.clone()
        if pose is not None:
            refined = exp_torch(pose) @ deltas[0, self._pose_index, :3, :3]
            deltas = deltas.index_put(
                (torch.tensor([0]), self._pose_index),
                torch.cat(
                    [
                        torch.cat([refined, deltas[0, self._pose_index, :3, 3:]], dim=2),
                        deltas[0, self._pose_index, 3:, :],
                    ],
                    dim=1,
                ),
            )
        return deltas

    def _anny_forward(
        self, shape: torch.Tensor, pose: torch.Tensor | None
    ) -> dict[str, torch.Tensor]:
        phenotypes = shape.clamp(0.0, 1.0)[None]
        return self._anny(pose_parameters=self._bone_deltas(pose), phenotype_kwargs=phenotypes)

    def _placement(self, params: BodyParameters) -> tuple[torch.Tensor, torch.Tensor]:
        rotation = exp_torch(params.global_rotation) @ self._canonical
        return rotation, params.translation

    def place(self, points_anny: torch.Tensor, params: BodyParameters) -> torch.Tensor:
        rotation, translation = self._placement(params)
        return (points_anny - self._pivot) @ rotation.T + translation

    def canonical_vertices(self, params: BodyParameters, *, with_pose: bool = True) -> torch.Tensor:
        out = self._anny_forward(params.shape, params.pose if with_pose else None)
        return out["vertices"][0]

    def forward(self, params: BodyParameters, *, with_pose: bool = True) -> BodyOutput:
        out = self._anny_forward(params.shape, params.pose if with_pose else None)
        vertices = self.place(out["vertices"][0], params)
        heads = self.place(out["bone_poses"][0, self._joint_index, :3, 3], params)
        joints = {name: heads[i] for i, name in enumerate(JOINTS_REPORTED)}
        return BodyOutput(vertices=vertices, joints=joints)

    # ---- anthropometry -------------------------------------------------------------------
    @torch.no_grad()
    def stature_m(self, params: BodyParameters) -> float:
        rest = self._anny(phenotype_kwargs=params.shape.clamp(0, 1)[None])["rest_vertices"]
        return float(self._anthropometry.height(rest)[0])

    @torch.no_grad()
    def mass_kg(self, params: BodyParameters) -> float:
        rest = self._anny(phenotype_kwargs=params.shape.clamp(0, 1)[None])["rest_vertices"]
        return float(self._anthropometry.mass(rest)[0])

    # ---- set-up --------------------------------------------------------------------------
    @torch.no_grad()
    def _solve_t_pose(self) -> torch.Tensor:
        """Bone deltas that bring the arms horizontal and straight (Anny's frame: ±x)."""
        labels = self.bone_labels
        deltas = torch.eye(4, dtype=self.dtype)[None, None].repeat(1, len(labels), 1, 1)
        shape = torch.tensor(REFERENCE_MALE_SHAPE, dtype=self.dtype)[None]
        chains = [("upperarm01", "lowerarm01"), ("lowerarm01", "wrist")]
        for _ in range(3):  # the local reference frames follow the parents: iterate to converge
            for side, sign in (("L", 1.0), ("R", -1.0)):
                for bone, child in chains:
                    out = self._anny(pose_parameters=deltas, phenotype_kwargs=shape)
                    heads = out["bone_poses"][0, :, :3, 3].double().numpy()
                    world = out["bone_poses"][0, :, :3, :3].double().numpy()
                    rest = out["rest_bone_poses"][0, :, :3, :3].double().numpy()
                    i = labels.index(f"{bone}.{side}")
                    j = labels.index(f"{child}.{side}")
                    correction = rotation_between(heads[j] - heads[i], np.array([sign, 0, 0]))
                    # express the world correction in the bone's posed reference axes
                    parent = int(self._anny.bone_parents[i])
                    frame = world[parent] @ rest[parent].T
                    local = frame.T @ correction @ frame
                    current = deltas[0, i, :3, :3].double().numpy()
                    deltas[0, i, :3, :3] = torch.as_tensor(local @ current, dtype=self.dtype)
        return deltas

    def _torso_faces(self) -> np.ndarray:
        """Faces not carried by the arms: the chest wall the ribs are placed in and projected
        on (in T-pose a ray through the axilla would otherwise run out along the arm)."""
        arm = np.array([b.startswith(ARM_BONE_PREFIXES) for b in self.bone_labels])
        weights = self._anny.vertex_bone_weights.double().numpy()
        bones = self._anny.vertex_bone_indices.numpy()
        arm_weight = (weights * arm[bones]).sum(axis=1)
        return ~(arm_weight[self.faces] > 0.5).any(axis=1)

    @torch.no_grad()
    def _find_landmarks(self) -> dict[str, int]:
        """Fixed skin vertex ids on the reference male in T-pose (Anny's frame), by rule."""
        out = self._anny(
            pose_parameters=self._t_pose,
            phenotype_kwargs=torch.tensor(REFERENCE_MALE_SHAPE, dtype=self.dtype)[None],
        )
        v = out["vertices"][0].double().numpy()
        heads = out["bone_poses"][0, :, :3, 3].double().numpy()
        labels = self.bone_labels
        clavicle_z = 0.5 * (
            heads[labels.index("clavicle.L"), 2] + heads[labels.index("clavicle.R"), 2]
        )
        anterior = v[:, 1] < 0
        midline = anterior & (np.abs(v[:, 0]) < 0.004)
        ids = np.flatnonzero(midline)
        jugular = int(ids[np.argmin(np.abs(v[ids, 2] - clavicle_z))])
        landmarks = {"jugular_notch": jugular}
        for _side, label in ((1.0, "L"), (-1.0, "R")):
            medial = heads[labels.index(f"clavicle.{label}"), 0]
            lateral = heads[labels.index(f"upperarm01.{label}"), 0]
            mcl_x = 0.5 * (medial + lateral)
            target_z = v[jugular, 2] - NIPPLE_BELOW_JUGULAR_M
            near = np.flatnonzero(
                anterior & (np.abs(v[:, 0] - mcl_x) < 0.008) & (np.abs(v[:, 2] - target_z) < 0.008)
            )
            side_name = "left" if label == "L" else "right"
            landmarks[f"nipple.{side_name}"] = int(near[np.argmin(v[near, 1])])
        navel_band = np.flatnonzero(midline & (v[:, 2] > 0.10) & (v[:, 2] < 0.20))
        landmarks["navel"] = int(navel_band[np.argmax(v[navel_band, 1])])
        return landmarks


@functools.lru_cache(maxsize=2)
def _cached_model(dtype_name: str) -> AnnyBodyModel:
    return AnnyBodyModel(dtype=getattr(torch, dtype_name))


def load_anny_body_model(dtype: torch.dtype = torch.float32) -> AnnyBodyModel:
    """The process-wide Anny model (first call builds Anny's cache, slow once)."""
    with _LOAD_LOCK:
        return _cached_model(str(dtype).removeprefix("torch."))
