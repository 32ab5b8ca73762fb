"""An AnatomyModel on disk as one .npz: bulk arrays as arrays, the rest as a JSON string."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from schemas.anatomy_model import AnatomyModel

_TUBE_ARRAYS = ("vertices", "faces", "centre_line")
_MODEL_ARRAYS = ("skin_vertices", "skin_faces", "skin_face_normals", "rib_direction")


def save_model(model: AnatomyModel, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {name: np.asarray(getattr(model, name)) for name in _MODEL_ARRAYS}
    tubes_meta = []
    for i, tube in enumerate(model.tubes):
        for name in _TUBE_ARRAYS:
            arrays[f"tube{i}_{name}"] = np.asarray(getattr(tube, name))
        tubes_meta.append(tube.model_dump(exclude=set(_TUBE_ARRAYS)))
    meta = model.model_dump(exclude={*_MODEL_ARRAYS, "tubes"})
    meta["tubes"] = tubes_meta
    meta["schema"] = model.SCHEMA
    meta["version"] = model.VERSION
    arrays["meta_json"] = np.array(json.dumps(meta))
    with path.open("wb") as handle:
        np.savez_compressed(handle, **arrays)
    return path


def load_model(path: Path) -> AnatomyModel:
    with np.load(Path(path), allow_pickle=False) as data:
        meta = json.loads(str(data["meta_json"]))
        if meta.pop("schema", AnatomyModel.SCHEMA) != AnatomyModel.SCHEMA:
            raise ValueError(f"{path} does not hold an AnatomyModel")
        meta.pop("version", None)
        for name in _MODEL_ARRAYS:
            meta[name] = data[name]
        for i, tube in enumerate(meta["tubes"]):
            for name in _TUBE_ARRAYS:
                tube[name] = data[f"tube{i}_{name}"]
        return AnatomyModel.model_validate(meta)
