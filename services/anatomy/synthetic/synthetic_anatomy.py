"""Synthetic skin and rib tubes, shaped like the anatomy service's output.

Used by the tests and by `services.bench.vf` until the anatomy service exists; the fitted
default patient (Anny skin + pleura's rib layer) replaces them there later. The tube is the
paper's: an elliptical cross-section swept along the centre line, full major axis λ·d̄ along
the skin normal, full minor axis 2/3 of it across the rib, along the skin.
"""

from __future__ import annotations

import numpy as np

import schemas


def tube_mesh(
    centre: np.ndarray,
    up: np.ndarray,
    semi_major: float,
    semi_minor: float,
    n_around: int = 32,
) -> tuple[np.ndarray, np.ndarray]:
    """Watertight, outward-oriented tube around a centre polyline (M,3), capped at both ends.

    `up` (M,3) or (3,) is the skin normal: the major axis lies along it, projected normal to
    the local tangent. Vertices lie on the analytic ellipses (the mesh is inscribed).
    """
    c = np.asarray(centre, dtype=np.float64)
    m = len(c)
    tang = np.gradient(c, axis=0)
    tang /= np.linalg.norm(tang, axis=1, keepdims=True)
    up = np.broadcast_to(np.asarray(up, dtype=np.float64), (m, 3))
    nrm = up - np.einsum("ij,ij->i", up, tang)[:, None] * tang
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    bin_ = np.cross(tang, nrm)
    phi = np.linspace(0.0, 2.0 * np.pi, n_around, endpoint=False)
    ring = (
        c[:, None, :]
        + semi_major * np.cos(phi)[None, :, None] * nrm[:, None, :]
        + semi_minor * np.sin(phi)[None, :, None] * bin_[:, None, :]
    )
    verts = np.concatenate([ring.reshape(-1, 3), c[:1], c[-1:]])
    i = np.arange(m - 1)[:, None]
    j = np.arange(n_around)[None, :]
    v00 = i * n_around + j
    v01 = i * n_around + (j + 1) % n_around
    v10 = v00 + n_around
    v11 = v01 + n_around
    side = np.concatenate(
        [np.stack([v00, v10, v11], -1).reshape(-1, 3), np.stack([v00, v11, v01], -1).reshape(-1, 3)]
    )
    # Each cap fan runs its ring edges against the side's: the side uses ring 0's edges as
    # j+1 -> j and the last ring's as j -> j+1, so the caps take them j -> j+1 and j+1 -> j
    # (every directed edge once: one consistently wound closed surface).
    s0, s1 = m * n_around, m * n_around + 1
    jj = np.arange(n_around)
    cap0 = np.stack([np.full(n_around, s0), jj, (jj + 1) % n_around], -1)
    last = (m - 1) * n_around
    cap1 = np.stack([np.full(n_around, s1), last + (jj + 1) % n_around, last + jj], -1)
    faces = np.concatenate([side, cap0, cap1]).astype(np.int64)
    if _volume(verts, faces) < 0:  # wound inward (it is, for a right-handed frame): flip all
        faces = faces[:, ::-1]
    return verts, faces.astype(np.int32)


def _volume(v: np.ndarray, f: np.ndarray) -> float:
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->", a, np.cross(b, c)) / 6.0)


def chest_height(x: np.ndarray, y: np.ndarray, z0: float = 0.25, rx: float = 0.18) -> np.ndarray:
    """Supine chest as a height field z(x, y) (x lateral, y toward the head, z up)."""
    return z0 - x * x / (2.0 * rx) - 0.05 * (y * y)


def chest_normal(x: np.ndarray, y: np.ndarray, rx: float = 0.18) -> np.ndarray:
    """Outward unit normal of `chest_height`."""
    g = np.stack([x / rx, 0.1 * y, np.ones_like(x)], axis=-1)
    return g / np.linalg.norm(g, axis=-1, keepdims=True)


def skin_patch(
    nx: int = 80, ny: int = 70, half_width: float = 0.2, y_range: tuple[float, float] = (-0.2, 0.15)
) -> tuple[np.ndarray, np.ndarray]:
    """Triangulated chest height field, faces oriented with +z (outward) normals."""
    xs = np.linspace(-half_width, half_width, nx)
    ys = np.linspace(y_range[0], y_range[1], ny)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    verts = np.stack([gx, gy, chest_height(gx, gy)], -1).reshape(-1, 3)
    i = np.arange(nx - 1)[:, None]
    j = np.arange(ny - 1)[None, :]
    v00 = i * ny + j
    v10 = v00 + ny
    v01 = v00 + 1
    v11 = v10 + 1
    faces = np.concatenate(
        [np.stack([v00, v10, v11], -1).reshape(-1, 3), np.stack([v00, v11, v01], -1).reshape(-1, 3)]
    )
    return verts, faces.astype(np.int32)


def rib_centre_line(side: str, rib: int, samples: int = 120) -> np.ndarray:
    """Centre line on the skin: ribs 25 mm apart, rising laterally, 3..17 cm from the midline."""
    s = -1.0 if side == "right" else 1.0
    lat = np.linspace(0.03, 0.17, samples)
    x = s * lat
    y = 0.09 - (rib - 1) * 0.025 + 0.25 * (lat - 0.03)
    return np.stack([x, y, chest_height(x, y)], -1)


def synthetic_model(
    *,
    n_around: int = 24,
    samples: int = 120,
    mean_border_distance: float = 0.006,
    lam: float = 3.0,
    skin_resolution: tuple[int, int] = (80, 70),
    model_id: str = "synthetic",
) -> schemas.AnatomyModel:
    """Skin patch + ribs 1..5 on both sides as an AnatomyModel (the wire contract)."""
    sv, sf = skin_patch(*skin_resolution)
    a, b, c = sv[sf[:, 0]], sv[sf[:, 1]], sv[sf[:, 2]]
    fn = np.cross(b - a, c - a)
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    lateral = np.array([1.0, 0.0, 0.0])
    rd = lateral - (fn @ lateral)[:, None] * fn
    rd /= np.linalg.norm(rd, axis=1, keepdims=True)
    major = lam * mean_border_distance
    tubes = []
    for side in ("right", "left"):
        for rib in range(1, 6):
            cl = rib_centre_line(side, rib, samples)
            up = chest_normal(cl[:, 0], cl[:, 1])
            v, f = tube_mesh(cl, up, major / 2.0, major / 3.0, n_around)
            tubes.append(
                schemas.RibTube(
                    rib=rib,
                    side=side,
                    vertices=v.astype(np.float32),
                    faces=f,
                    centre_line=cl.astype(np.float32),
                    mean_border_distance_m=mean_border_distance,
                    major_axis_m=major,
                    minor_axis_m=major * 2.0 / 3.0,
                )
            )
    return schemas.AnatomyModel(
        epoch=0,
        seq=0,
        send_time_ns=0,
        model_id=model_id,
        subject_id="synthetic",
        body_model="synthetic",
        skin_vertices=sv.astype(np.float32),
        skin_faces=sf,
        skin_face_normals=fn.astype(np.float32),
        rib_direction=rd.astype(np.float32),
        tubes=tubes,
    )
