"""SO(3) in torch, where the body fit needs gradients: the exponential of rotation vectors.

`exp_torch` is Rodrigues' formula on (..., 3) tensors, differentiable through zero angle
(the fit's pose and global rotation start there). `exp_array` evaluates the same torch
arithmetic on numpy arrays, and `rotation_between` builds on it: the simulated captures'
calibration errors and the fit's rib-cage correction use them, so they round as they always
have (the fit, and every exam on its model, depend on those bits). The plain-float
rotations are `so3`'s.
"""

from __future__ import annotations

import numpy as np
import torch


def exp_torch(rotvec: torch.Tensor) -> torch.Tensor:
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


def exp_array(rotvec: np.ndarray) -> np.ndarray:
    """`exp_torch` of a float64 numpy array, as a numpy array."""
    return exp_torch(torch.as_tensor(np.asarray(rotvec, dtype=np.float64))).numpy()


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
        return exp_array(perp / np.linalg.norm(perp) * np.pi)
    return exp_array(axis / s * np.arctan2(s, c))
