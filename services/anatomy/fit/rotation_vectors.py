"""Rotation vectors to matrices in torch and numpy (Rodrigues), safe at zero angle."""

from __future__ import annotations

import numpy as np
import torch


def rotvec_to_matrix(rotvec: torch.Tensor) -> torch.Tensor:
    """(..., 3) rotation vectors to (..., 3, 3) matrices, differentiable through zero."""
    theta_sq = (rotvec * rotvec).sum(-1, keepdim=True)
    theta = torch.sqrt(theta_sq + 1e-12)
    small = theta_sq < 1e-8
    # sin(t)/t and (1-cos(t))/t^2 with their Taylor series near zero
    a = torch.where(small, 1.0 - theta_sq / 6.0, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta_sq / 24.0, (1.0 - torch.cos(theta)) / (theta_sq + 1e-12))
    x, y, z = rotvec.unbind(-1)
    zero = torch.zeros_like(x)
    k = torch.stack([zero, -z, y, z, zero, -x, -y, x, zero], dim=-1).reshape(
        (*rotvec.shape[:-1], 3, 3)
    )
    eye = torch.eye(3, dtype=rotvec.dtype, device=rotvec.device).expand_as(k)
    return eye + a[..., None] * k + b[..., None] * (k @ k)


def rotvec_to_matrix_np(rotvec: np.ndarray) -> np.ndarray:
    return rotvec_to_matrix(torch.as_tensor(np.asarray(rotvec, dtype=np.float64))).numpy()


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest rotation matrix taking direction a onto direction b."""
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s = np.linalg.norm(axis)
    c = float(np.clip(a @ b, -1.0, 1.0))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        perp = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(perp) < 1e-6:
            perp = np.cross(a, [0.0, 1.0, 0.0])
        return rotvec_to_matrix_np(perp / np.linalg.norm(perp) * np.pi)
    return rotvec_to_matrix_np(axis / s * np.arctan2(s, c))


def matrix_to_rotvec_np(matrix: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(matrix).as_rotvec()
