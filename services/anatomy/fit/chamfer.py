"""Nearest neighbours for the Chamfer distance between scan points and skin vertices.

The fast path never forms the all-pairs matrix: a KD-tree over the skin vertices (rebuilt
every few iterations, as they move slowly) and one over the fixed scan give the
correspondences, and the loss is evaluated on the gathered pairs, so its gradient is the
Chamfer gradient for those correspondences. The dense path (the authors' recipe, kept for the
benchmark) finds the same neighbours by an exhaustive chunked search every iteration.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial import cKDTree

DENSE_CHUNK = 2048


def nearest_kdtree(
    queries: np.ndarray, reference: np.ndarray | cKDTree
) -> tuple[np.ndarray, np.ndarray]:
    tree = reference if isinstance(reference, cKDTree) else cKDTree(reference)
    distance, index = tree.query(queries, k=1)
    return distance, index


@torch.no_grad()
def nearest_dense(queries: torch.Tensor, reference: torch.Tensor) -> torch.Tensor:
    """Index of the nearest reference row for each query, by exhaustive search in chunks."""
    indices = []
    for start in range(0, len(queries), DENSE_CHUNK):
        block = torch.cdist(queries[start : start + DENSE_CHUNK], reference)
        indices.append(block.argmin(dim=1))
    return torch.cat(indices)


def geman_mcclure(squared: torch.Tensor, scale_m: float) -> torch.Tensor:
    """Robust penalty: quadratic near zero, saturating beyond `scale_m` (outliers, unseen)."""
    c2 = scale_m * scale_m
    return squared * c2 / (squared + c2)


def chamfer_mm(
    scan: np.ndarray, vertices: np.ndarray, vertex_mask: np.ndarray | None = None
) -> float:
    """Symmetric Chamfer distance (mean of the two mean NN distances), millimetres."""
    to_model, _ = nearest_kdtree(scan, vertices)
    model = vertices if vertex_mask is None else vertices[vertex_mask]
    to_scan, _ = nearest_kdtree(model, scan)
    return float(500.0 * (to_model.mean() + to_scan.mean()))
