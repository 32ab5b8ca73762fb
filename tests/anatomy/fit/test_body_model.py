"""Anny behind the body-model interface: T-pose, placement, landmarks, gradients."""

from __future__ import annotations

import numpy as np
import torch


def test_t_pose_arms_are_horizontal_and_patient_faces_minus_x(body_model):
    params = body_model.default_parameters()
    with torch.no_grad():
        joints = {k: v.numpy() for k, v in body_model.forward(params).joints.items()}
    for side, sign in (("L", -1.0), ("R", 1.0)):
        arm = joints[f"wrist.{side}"] - joints[f"upperarm01.{side}"]
        arm /= np.linalg.norm(arm)
        assert arm @ np.array([0.0, sign, 0.0]) > 0.99  # patient's left is −y
    notch = body_model.forward(params).vertices[body_model.landmark_vertex_ids["jugular_notch"]]
    assert float(notch[0]) < float(joints["neck01"][0])  # the chest faces −x


def test_reference_male_is_about_1_75_m(body_model):
    assert abs(body_model.stature_m(body_model.default_parameters()) - 1.75) < 0.02


def test_every_parameter_group_gets_a_gradient(body_model):
    params = body_model.default_parameters()
    for name in ("translation", "global_rotation", "pose", "shape"):
        getattr(params, name).requires_grad_(True)
    body_model.forward(params).vertices[:, 0].sum().backward()
    for name in ("translation", "global_rotation", "pose", "shape"):
        grad = getattr(params, name).grad
        assert grad is not None and torch.isfinite(grad).all() and grad.abs().sum() > 0


def test_landmarks_and_torso_faces(body_model):
    ids = body_model.landmark_vertex_ids
    assert set(ids) >= {"jugular_notch", "nipple.left", "nipple.right", "navel"}
    mask = body_model.torso_face_mask
    assert mask.shape == (len(body_model.faces),)
    assert 0.3 < mask.mean() < 0.95
