"""The study's patients on disk: synthesised once, fitted once, kept under runs/subjects/.

`default` is the demo's embedded patient (made by the same logic as `pleura demo`); any other
name is drawn from the paper's expert cohort (adult males, 1.75 ± 0.08 m, 81 ± 14 kg: see
`sample_subject_spec`) with the seed its number gives (study-p3 → 3).
"""

from __future__ import annotations

import json
from pathlib import Path

from services.anatomy.service import commands
from services.demo.default_patient import default_patient, fitted_model
from services.study.design import patient_seed
from services.study.reachability import exam_point_reach, out_of_reach

PLACEMENT_STEP_M = 0.01
PLACEMENT_MAX_M = 0.08
"""A patient whose exam points the robot cannot reach is stood closer, 1 cm at a time, up to
8 cm, as a technician would place them: see `services/study/reachability.py`."""


def synthesised(name: str, root: Path) -> Path:
    """The patient's folder, synthesised (and placed within the robot's reach) if new."""
    folder = Path(root) / "subjects" / name
    if name == "default":
        return default_patient(Path(root))
    if (folder / "captures" / "captures.json").exists():
        return folder
    closer = 0.0
    while True:
        synthesise(name, folder, closer)
        missed = out_of_reach(exam_point_reach(folder))
        if not missed or closer >= PLACEMENT_MAX_M - 1e-9:
            break
        closer = round(closer + PLACEMENT_STEP_M, 3)
        print(f"  {name}: {', '.join(missed)} out of the robot's reach; standing the patient "
              f"{100 * closer:.0f} cm closer", flush=True)  # fmt: skip
    (folder / "placement.json").write_text(
        json.dumps({"closer_m": closer, "out_of_reach": missed}, indent=2)
    )
    return folder


def synthesise(name: str, folder: Path, closer_m: float) -> None:
    """Patient `name` (its seed from its number) into `folder`, stood `closer_m` closer to
    the robot than drawn."""
    print(f"  synthesising patient {name} (seed {patient_seed(name)}) ...", flush=True)
    commands.synth(name, patient_seed(name), folder, closer_m=closer_m)


def fitted(name: str, folder: Path) -> Path:
    return fitted_model(folder, name)


def served_model(model: Path, out: Path, rib_offset_mm: float, lam: float | None) -> Path:
    """The fitted model, or a copy with the model-error knobs applied (written to `out`)."""
    if not rib_offset_mm and lam is None:
        return Path(model)
    from services.anatomy.service.model_io import load_model, save_model
    from services.study.model_error import apply_model_error

    return save_model(apply_model_error(load_model(model), rib_offset_mm, lam), out)
