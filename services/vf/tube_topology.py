"""Adjacency, convexity and pseudonormals of the rib-tube meshes, computed once per mesh.

Li et al.'s local approximation needs, for a closest point on an edge or a vertex, whether
the surface there is convex (use the sphere-tangent plane, Condition 2) or concave/flat (use
the face plane, Condition 3). Angle-weighted pseudonormals (Bærentzen & Aanæs 2005) give a
correct inside/outside sign for the nearest feature, which the inside-tube policy needs.
Everything is a plain numpy array so the structure pickles and ships between processes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Column layout of `tri_data` (one row per triangle, float64).
V0, V1 = 0, 9  # corners a, b, c
E0, E1 = 9, 18  # edge vectors b-a, c-b, a-c
M0, M1 = 18, 27  # in-plane inward edge normals n × e_j
N0, N1 = 27, 30  # unit face normal (outward)
L0, L1 = 30, 33  # 1 / |e_j|²
TRI_COLS = 33

CONVEX_EPS = 1e-4
"""An edge is convex when the neighbour bends away by more than this (rad); a flat or concave
edge uses the face plane (Condition 3), which is exact for a flat one."""
CONCAVE_EPS = 1e-2
"""A vertex is convex unless an incident edge bends toward the normal by more than this
(rad): the near-flat diagonals of a swept tube's quads must not spoil a convex vertex."""


@dataclass(frozen=True)
class TubeTopology:
    """One merged triangle mesh of all tubes, with the per-feature data the fixture needs.

    Features of triangle t: local 0..2 = edges (a,b), (b,c), (c,a); 3..5 = vertices a, b, c.
    `feat_id` numbers them globally: faces 0..T-1, edges T..T+E-1, vertices T+E..
    """

    vertices: np.ndarray  # (V,3)
    faces: np.ndarray  # (T,3) int32
    face_tube: np.ndarray  # (T,) int32, index into `rib_ids`
    rib_ids: np.ndarray  # (n_tubes,) int32, side*100 + rib
    tri_data: np.ndarray  # (T,33)
    feat_id: np.ndarray  # (T,6) int64
    feat_convex: np.ndarray  # (T,6) bool
    edge_pseudonormal: np.ndarray  # (E,3)
    vertex_pseudonormal: np.ndarray  # (V,3)
    edge_convex: np.ndarray  # (E,) bool
    vertex_convex: np.ndarray  # (V,) bool
    boundary_edges: int

    @property
    def n_triangles(self) -> int:
        return int(self.faces.shape[0])

    def pseudonormal(self, feature: int) -> np.ndarray:
        """Pseudonormal of a global feature id (face, edge or vertex)."""
        t = self.n_triangles
        e = self.edge_pseudonormal.shape[0]
        if feature < t:
            return self.tri_data[feature, N0:N1]
        if feature < t + e:
            return self.edge_pseudonormal[feature - t]
        return self.vertex_pseudonormal[feature - t - e]

    @classmethod
    def build(
        cls,
        meshes: list[tuple[np.ndarray, np.ndarray]],
        rib_ids: list[int],
    ) -> TubeTopology:
        """Merge the tube meshes, orient each outward, and precompute everything.

        Each tube must be a closed, consistently wound surface (every edge shared by two
        faces that run it in opposite directions): the inside/outside signs, the convexity
        of edges and the interior map all rest on it. A tube that is not is refused with a
        ValueError naming it; which way it is wound does not matter (it is turned outward).
        """
        verts, faces, tube = [], [], []
        off = 0
        for k, (v, f) in enumerate(meshes):
            v = np.asarray(v, dtype=np.float64).reshape(-1, 3)
            f = np.asarray(f, dtype=np.int64).reshape(-1, 3)
            if f.size and _signed_volume(v, f) < 0.0:
                f = f[:, ::-1]
            verts.append(v)
            faces.append(f + off)
            tube.append(np.full(len(f), k, dtype=np.int32))
            off += len(v)
        v = np.concatenate(verts) if verts else np.zeros((0, 3))
        f = np.concatenate(faces) if faces else np.zeros((0, 3), dtype=np.int64)
        ft = np.concatenate(tube) if tube else np.zeros(0, dtype=np.int32)
        return cls._from_merged(v, f, ft, np.asarray(rib_ids, dtype=np.int32))

    @classmethod
    def _from_merged(
        cls, v: np.ndarray, f: np.ndarray, ft: np.ndarray, rib_ids: np.ndarray
    ) -> TubeTopology:
        t = len(f)
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        e = np.stack([b - a, c - b, a - c], axis=1)  # (T,3,3)
        n = np.cross(e[:, 0], -e[:, 2])
        area2 = np.linalg.norm(n, axis=1)
        n = n / np.where(area2 > 0, area2, 1.0)[:, None]
        m = np.cross(n[:, None, :], e)  # inward in-plane edge normals
        len2 = np.einsum("tij,tij->ti", e, e)
        tri = np.empty((t, TRI_COLS))
        tri[:, V0:V1] = np.stack([a, b, c], axis=1).reshape(t, 9)
        tri[:, E0:E1] = e.reshape(t, 9)
        tri[:, M0:M1] = m.reshape(t, 9)
        tri[:, N0:N1] = n
        tri[:, L0:L1] = 1.0 / np.where(len2 > 0, len2, 1.0)

        # Edges: unique unordered vertex pairs; tri_edges[t, j] for edge (v_j, v_j+1).
        pairs = np.stack([f, np.roll(f, -1, axis=1)], axis=2).reshape(-1, 2)
        key = np.sort(pairs, axis=1)
        ukey, inv = np.unique(key[:, 0] * (len(v) + 1) + key[:, 1], return_inverse=True)
        uniq = np.stack([ukey // (len(v) + 1), ukey % (len(v) + 1)], axis=1)
        inv = inv.reshape(-1)
        n_e = len(uniq)
        tri_edges = inv.reshape(t, 3)
        # The (up to) two faces of each edge and the vertex opposite it in each face.
        order = np.argsort(inv, kind="stable")
        counts = np.bincount(inv, minlength=n_e)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        first = order[starts]
        second = np.where(counts >= 2, order[np.minimum(starts + 1, len(order) - 1)], -1)
        _refuse_open_or_inconsistent(pairs, counts, first, second, ft, rib_ids)
        f1, j1 = first // 3, first % 3
        f2, j2 = second // 3, second % 3
        has2 = second >= 0
        opp2 = f[np.where(has2, f2, f1), (np.where(has2, j2, j1) + 2) % 3]
        p0 = v[uniq[:, 0]]
        d = v[opp2] - p0
        dn = np.linalg.norm(d, axis=1)
        bend = np.einsum("ij,ij->i", n[f1], d) / np.where(dn > 0, dn, 1.0)
        edge_concave = has2 & (bend > CONCAVE_EPS)
        edge_convex = ~has2 | (bend < -CONVEX_EPS)
        epn = n[f1] + np.where(has2[:, None], n[np.where(has2, f2, f1)], 0.0)
        epn /= np.maximum(np.linalg.norm(epn, axis=1), 1e-300)[:, None]

        # Vertices: convex when no incident edge is concave (flat ones allowed).
        n_v = len(v)
        vconv = np.ones(n_v, dtype=bool)
        bad = edge_concave
        vconv[uniq[bad, 0]] = False
        vconv[uniq[bad, 1]] = False
        vpn = np.zeros((n_v, 3))
        for j in range(3):
            u1 = e[:, j]  # from corner j to j+1
            u2 = -e[:, (j + 2) % 3]  # from corner j to j+2
            cosang = np.einsum("ij,ij->i", u1, u2) / np.maximum(
                np.linalg.norm(u1, axis=1) * np.linalg.norm(u2, axis=1), 1e-300
            )
            ang = np.arccos(np.clip(cosang, -1.0, 1.0))
            np.add.at(vpn, f[:, j], ang[:, None] * n)
        vpn /= np.maximum(np.linalg.norm(vpn, axis=1), 1e-300)[:, None]

        feat = np.empty((t, 6), dtype=np.int64)
        feat[:, :3] = t + tri_edges
        feat[:, 3:] = t + n_e + f
        fconv = np.empty((t, 6), dtype=bool)
        fconv[:, :3] = edge_convex[tri_edges]
        fconv[:, 3:] = vconv[f]
        return cls(
            vertices=v,
            faces=f.astype(np.int32),
            face_tube=ft.astype(np.int32),
            rib_ids=rib_ids,
            tri_data=tri,
            feat_id=feat,
            feat_convex=fconv,
            edge_pseudonormal=epn,
            vertex_pseudonormal=vpn,
            edge_convex=edge_convex,
            vertex_convex=vconv,
            boundary_edges=int((~has2).sum()),
        )


def _refuse_open_or_inconsistent(
    pairs: np.ndarray,
    counts: np.ndarray,
    first: np.ndarray,
    second: np.ndarray,
    face_tube: np.ndarray,
    rib_ids: np.ndarray,
) -> None:
    """ValueError unless every edge has exactly two faces that run it in opposite directions
    (per edge: its first and second directed occurrences in `pairs`)."""
    open_ = counts == 1
    shared = counts > 2
    two = counts == 2
    same_way = np.zeros_like(two)
    same_way[two] = pairs[first[two], 0] == pairs[second[two], 0]
    bad = open_ | shared | same_way
    if not bad.any():
        return
    lines = []
    tube_of_edge = face_tube[first // 3]
    for k in np.unique(tube_of_edge[bad]):
        mine = tube_of_edge == k
        rib = int(rib_ids[k]) if k < len(rib_ids) else int(k)
        lines.append(
            f"tube of rib id {rib}: {int((open_ & mine).sum())} boundary edges, "
            f"{int((same_way & mine).sum())} edges run the same way by both faces, "
            f"{int((shared & mine).sum())} edges shared by more than two faces"
        )
    raise ValueError(
        "a rib tube must be a closed, consistently wound triangle mesh; " + "; ".join(lines)
    )


def _signed_volume(v: np.ndarray, f: np.ndarray) -> float:
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->", a, np.cross(b, c)) / 6.0)
