"""The body-model interface the fit and the rib layer use, whatever model sits behind it.

The embedded backend is Anny (`anny_body_model.py`). A SKEL backend (the paper's model) can be
added by a user who holds SKEL's files; it would need:
- the SKEL model files (`skel_male.pkl` / `skel_female.pkl`, non-commercial licence, not
  shippable) and the `skel` package's torch layer;
- `forward(params)` mapping `translation`, `global_rotation` and `pose` (the T-pose relevant
  entries of q ∈ R^46: lumbar/thorax, scapulae, shoulders, elbows) and `shape` (β ∈ R^10) to
  skin vertices and joint positions in the robot base frame;
- `joint_positions` naming at least "pelvis", "neck", "clavicle.R/L" and "upperarm.R/L" (SKEL's
  joints pelvis, lumbar/thorax/head, scapula and humerus heads serve);
- `landmark_vertex_ids` for "nipple.R/L" and "navel" on SKEL's SMPL topology;
- optionally SKEL's own bone meshes, which would replace the parametric rib cage of
  `rib_cage.py` by the annotated rib-border vertex indices, as the paper does.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import torch


@dataclass
class BodyParameters:
    """Free parameters of a fit: placement, pose refinement and shape, as torch tensors.

    translation (3,) metres; global_rotation (3,) rotation vector about the model's pivot,
    applied after the canonical placement; pose (K, 3) rotation vectors of the refined bones
    on top of the T-pose; shape (S,) model shape coefficients (Anny phenotypes in [0, 1]).
    """

    translation: torch.Tensor
    global_rotation: torch.Tensor
    pose: torch.Tensor
    shape: torch.Tensor

    def detached(self) -> BodyParameters:
        return BodyParameters(
            self.translation.detach().clone(),
            self.global_rotation.detach().clone(),
            self.pose.detach().clone(),
            self.shape.detach().clone(),
        )

    def as_dict(self) -> dict[str, list]:
        return {
            "translation": self.translation.detach().cpu().tolist(),
            "global_rotation": self.global_rotation.detach().cpu().tolist(),
            "pose": self.pose.detach().cpu().tolist(),
            "shape": self.shape.detach().cpu().tolist(),
        }


@dataclass
class BodyOutput:
    """Posed skin and joints in the robot base frame (torch, differentiable)."""

    vertices: torch.Tensor
    joints: dict[str, torch.Tensor] = field(default_factory=dict)


class BodyModel(Protocol):
    """What the fit, the rib layer and the synthetic subjects need from a body model."""

    name: str
    faces: np.ndarray
    """(F, 3) int triangles of the skin, outward orientation."""
    shape_labels: list[str]
    pose_bone_labels: list[str]
    landmark_vertex_ids: dict[str, int]
    torso_face_mask: np.ndarray
    """(F,) True on faces of the trunk (not the arms): where ribs are placed and projected."""

    def default_parameters(self) -> BodyParameters: ...

    def forward(self, params: BodyParameters, *, with_pose: bool = True) -> BodyOutput: ...

    def canonical_vertices(self, params: BodyParameters) -> torch.Tensor:
        """Skin of `params` before the global placement (used to speed up rigid stages)."""
        ...

    def place(self, vertices: torch.Tensor, params: BodyParameters) -> torch.Tensor:
        """Apply the global placement (rotation about the pivot, then translation)."""
        ...

    def stature_m(self, params: BodyParameters) -> float: ...

    def mass_kg(self, params: BodyParameters) -> float: ...
