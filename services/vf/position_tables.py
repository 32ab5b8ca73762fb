"""Per-triangle affine tables of the position fixture, precomputed once per mesh.

The fixture evaluates, every cycle, many functions of the probe position y = x − origin for
each candidate triangle; all of them are affine in y (or affine after subtracting |y|²), so
one matrix product per cycle evaluates them all. Plain arrays: built with the rest of the
FixtureGeometry, outside the control loop's process, and shipped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.vf.tube_topology import E0, E1, L0, L1, M0, M1, N0, N1, V0, V1, TubeTopology


@dataclass(frozen=True)
class PositionTables:
    sphere: np.ndarray  # (T,4)
    affine: np.ndarray  # (T,64)
    cp: np.ndarray  # (T*7,12)
    convex7: np.ndarray  # (T*7,) bool: feature k of triangle t is convex (0 = face: False)
    face_rib: np.ndarray  # (T,) int32 rib id of each triangle

    @classmethod
    def build(cls, topology: TubeTopology, origin: np.ndarray, reach: float) -> PositionTables:
        sphere, affine, cp = affine_tables(topology, origin, reach)
        conv7 = np.zeros((topology.n_triangles, 7), dtype=bool)
        conv7[:, 1:] = topology.feat_convex
        rib = topology.rib_ids[topology.face_tube].astype(np.int32)
        return cls(sphere, affine, cp, conv7.reshape(-1), rib)


def affine_tables(
    topology: TubeTopology, origin: np.ndarray, reach: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per triangle, affine functions of y = x − origin evaluated with one matmul per cycle.

    sphere (T,4): −2c·y + |c|² − (reach + ρ)² ≤ −|y|²  ⇔  bounding sphere within reach.
    affine (T,16,4), rows: s_j = (y − v_j)·m_j (inside edge j when ≥ 0), h = (y − v_0)·n,
    τ'_j = (y − v_j)·e_j/|e_j|² − ½ (edge interior when |τ'| < ½), w_j = (y − v_j)·e_j,
    q_j = |y − v_j|² − |y|² (vertex j), p_j = q_j − ½ w_j (so p_j − τ'_j w_j is the squared
    distance to the line of edge j, minus |y|²).
    cp_affine (T·7,12): per feature k (0 face, 1-3 edge j, 4-6 vertex j) the 3×4 affine map
    y ↦ y − CP_k(y) (face: n nᵀ(y − v_0); edge: (I − êêᵀ)(y − v_j); vertex: y − v_j).
    """
    td = topology.tri_data
    t = td.shape[0]
    v = td[:, V0:V1].reshape(t, 3, 3) - origin
    e = td[:, E0:E1].reshape(t, 3, 3)
    m = td[:, M0:M1].reshape(t, 3, 3)
    n = td[:, N0:N1]
    il = td[:, L0:L1]
    c = v.mean(axis=1)
    rho = np.linalg.norm(v - c[:, None, :], axis=2).max(axis=1)
    sphere = np.concatenate(
        [-2.0 * c, (np.einsum("ij,ij->i", c, c) - (reach + rho) ** 2)[:, None]], axis=1
    )
    g = np.zeros((t, 16, 4))
    g[:, 0:3, :3] = m
    g[:, 0:3, 3] = -np.einsum("tij,tij->ti", v, m)
    g[:, 3, :3] = n
    g[:, 3, 3] = -np.einsum("ij,ij->i", v[:, 0], n)
    ve = np.einsum("tij,tij->ti", v, e)
    g[:, 4:7, :3] = e * il[:, :, None]
    g[:, 4:7, 3] = -ve * il - 0.5
    g[:, 7:10, :3] = e
    g[:, 7:10, 3] = -ve
    g[:, 10:13, :3] = -2.0 * v
    g[:, 10:13, 3] = np.einsum("tij,tij->ti", v, v)
    g[:, 13:16] = g[:, 10:13] - 0.5 * g[:, 7:10]
    cp = np.zeros((t, 7, 3, 4))
    nn = n[:, :, None] * n[:, None, :]
    cp[:, 0, :, :3] = nn
    cp[:, 0, :, 3] = -np.einsum("tij,tj->ti", nn, v[:, 0])
    eye = np.eye(3)
    for j in range(3):
        u = e[:, j] * np.sqrt(il[:, j])[:, None]
        pj = eye - u[:, :, None] * u[:, None, :]
        cp[:, 1 + j, :, :3] = pj
        cp[:, 1 + j, :, 3] = -np.einsum("tij,tj->ti", pj, v[:, j])
        cp[:, 4 + j, :, :3] = eye
        cp[:, 4 + j, :, 3] = -v[:, j]
    return np.ascontiguousarray(sphere), g.reshape(t, 64), cp.reshape(t * 7, 12)
