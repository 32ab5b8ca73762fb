"""Everything heavy the fixtures precompute, as plain numpy arrays: build anywhere, ship,
swap.

`FixtureGeometry.build(model, params)` costs from ~0.1 s (tens of thousands of triangles) to
tens of seconds (1 M); the follower's 1 kHz loop must not pay it. Build it in another process,
ship it (pickle, or `arrays()` written and memory-mapped by whoever owns the files: the
follower site's `geometry_files`), rebuild it with `from_arrays`, then hand it to
`VirtualFixtures.swap_geometry`, which only rebinds references (microseconds). Arrays in,
arrays out: this module reads and writes no files.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

import schemas
from services.vf.params import VFParams
from services.vf.position_tables import PositionTables
from services.vf.skin_neighbourhood import SkinNeighbourhood
from services.vf.triangle_index import TriangleIndex
from services.vf.tube_interior import TubeInterior
from services.vf.tube_topology import V0, V1, TubeTopology

_PARTS = {
    "topology": TubeTopology,
    "index": TriangleIndex,
    "interior": TubeInterior,
    "skin": SkinNeighbourhood,
    "tables": PositionTables,
}


@dataclass(frozen=True)
class FixtureGeometry:
    topology: TubeTopology
    index: TriangleIndex
    interior: TubeInterior
    skin: SkinNeighbourhood
    tables: PositionTables
    model_id: str
    lookup_radius_m: float
    """The index was built for this look-up radius; the fixture refuses another."""

    @classmethod
    def build(cls, model: schemas.AnatomyModel, params: VFParams | None = None) -> FixtureGeometry:
        return cls.build_from_arrays(
            tubes=[(t.vertices, t.faces) for t in model.tubes],
            rib_ids=[t.rib_id for t in model.tubes],
            skin_vertices=model.skin_vertices,
            skin_faces=model.skin_faces,
            skin_normals=model.skin_face_normals,
            rib_direction=model.rib_direction,
            params=params,
            model_id=model.model_id,
        )

    @classmethod
    def build_from_arrays(
        cls,
        *,
        tubes: list[tuple[np.ndarray, np.ndarray]],
        rib_ids: list[int],
        skin_vertices: np.ndarray,
        skin_faces: np.ndarray,
        skin_normals: np.ndarray,
        rib_direction: np.ndarray,
        params: VFParams | None = None,
        model_id: str = "",
    ) -> FixtureGeometry:
        p = params or VFParams()
        topo = TubeTopology.build(tubes, rib_ids)
        corners = topo.tri_data[:, V0:V1].reshape(-1, 3, 3)
        r = p.lookup_radius_m
        index = TriangleIndex.build(corners, r, p.index_cell_m)
        return cls(
            topology=topo,
            index=index,
            tables=PositionTables.build(topo, index.origin, r),
            interior=TubeInterior.build(corners, p.interior_voxel_m),
            skin=SkinNeighbourhood.build(
                skin_vertices,
                skin_faces,
                skin_normals,
                rib_direction,
                k=p.skin_neighbourhood_faces,
                cell=p.skin_cell_m,
                reach=max(p.near_skin_distance_m, 0.06),
            ),
            model_id=model_id,
            lookup_radius_m=r,
        )

    # --- shipping -----------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        """Every array of the geometry under a flat name ("part.field", plus "model_id" and
        "lookup_radius_m"): what a site writes to disk, maps or sends; `from_arrays` takes it
        back. Views of the geometry's own arrays, no copies."""
        out: dict[str, np.ndarray] = {
            "model_id": np.array(self.model_id),
            "lookup_radius_m": np.array(self.lookup_radius_m),
        }
        for name in _PARTS:
            part = getattr(self, name)
            for f in dataclasses.fields(part):
                out[f"{name}.{f.name}"] = np.asarray(getattr(part, f.name))
        return out

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> FixtureGeometry:
        """The geometry whose `arrays()` these are. Arrays are used as given (not copied),
        so memory-mapped ones stay mapped: pass plain ndarray views (np.asarray) of
        writable arrays, of the dtypes `arrays()` gave, or the compiled kernels see another
        type and compile again at their first cycle."""
        parts = {}
        for name, kind in _PARTS.items():
            kw = {}
            for f in dataclasses.fields(kind):
                kw[f.name] = _restore(arrays[f"{name}.{f.name}"], str(f.type))
            parts[name] = kind(**kw)
        return cls(
            **parts,
            model_id=str(arrays["model_id"]),
            lookup_radius_m=float(arrays["lookup_radius_m"]),
        )


def _restore(a: np.ndarray, kind: str) -> Any:
    if kind.startswith("tuple"):
        return tuple(int(v) for v in a)
    if kind == "float":
        return float(a)
    if kind == "int":
        return int(a)
    if kind == "str":
        return str(a)
    return a
