"""Everything heavy the fixtures precompute, as plain numpy arrays: build anywhere, ship,
swap.

`FixtureGeometry.build(model, params)` costs from ~0.1 s (tens of thousands of triangles) to
tens of seconds (1 M); the follower's 1 kHz loop must not pay it. Build it in another process
(or ship it with the model) with `to_npz`/pickle, then hand it to
`VirtualFixtures.swap_geometry`, which only rebinds references (microseconds).
"""

from __future__ import annotations

import dataclasses
import io
from dataclasses import dataclass
from pathlib import Path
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
    def to_npz(self, path: str | Path | io.BytesIO) -> None:
        out: dict[str, Any] = {"model_id": np.array(self.model_id),
                               "lookup_radius_m": np.array(self.lookup_radius_m)}  # fmt: skip
        for name in _PARTS:
            part = getattr(self, name)
            for f in dataclasses.fields(part):
                out[f"{name}.{f.name}"] = np.asarray(getattr(part, f.name))
        np.savez(path, **out)

    def to_directory(self, directory: str | Path) -> None:
        """One .npy per array, so a receiver can memory-map instead of copying (below)."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        for name, array in self._arrays().items():
            np.save(directory / f"{name}.npy", array, allow_pickle=False)

    @classmethod
    def from_directory(cls, directory: str | Path, mmap: bool = True) -> FixtureGeometry:
        """Load what `to_directory` wrote. With `mmap` the arrays are mapped, not read: a
        100 MB geometry loads in milliseconds and pages in as the fixtures touch it, which is
        what lets a 1 kHz loop's process take a new model without a stall."""
        directory = Path(directory)
        mode = "c" if mmap else None
        # np.asarray: a plain ndarray view of the mapping; indexing a np.memmap builds a
        # memmap object each time, a measured few per cent of a follower cycle. Mapped
        # copy-on-write ("c", nothing is ever written) so the arrays are writable: to the
        # compiled kernels a read-only array is another type, compiled at its first cycle.
        return cls._from_arrays(
            lambda key: np.asarray(
                np.load(directory / f"{key}.npy", mmap_mode=mode, allow_pickle=False)
            )
        )

    def _arrays(self) -> dict[str, np.ndarray]:
        out: dict[str, Any] = {"model_id": np.array(self.model_id),
                               "lookup_radius_m": np.array(self.lookup_radius_m)}  # fmt: skip
        for name in _PARTS:
            part = getattr(self, name)
            for f in dataclasses.fields(part):
                out[f"{name}.{f.name}"] = np.asarray(getattr(part, f.name))
        return out

    @classmethod
    def _from_arrays(cls, get: Any) -> FixtureGeometry:
        parts = {}
        for name, kind in _PARTS.items():
            kw = {}
            for f in dataclasses.fields(kind):
                kw[f.name] = _restore(get(f"{name}.{f.name}"), str(f.type))
            parts[name] = kind(**kw)
        return cls(
            **parts,
            model_id=str(get("model_id")),
            lookup_radius_m=float(get("lookup_radius_m")),
        )

    @classmethod
    def from_npz(cls, path: str | Path | io.BytesIO) -> FixtureGeometry:
        with np.load(path) as z:
            parts = {}
            for name, kind in _PARTS.items():
                kw = {}
                for f in dataclasses.fields(kind):
                    kw[f.name] = _restore(z[f"{name}.{f.name}"], str(f.type))
                parts[name] = kind(**kw)
            return cls(
                **parts,
                model_id=str(z["model_id"]),
                lookup_radius_m=float(z["lookup_radius_m"]),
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
