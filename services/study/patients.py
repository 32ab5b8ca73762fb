"""The study's patients on disk: synthesised once, fitted once, kept under runs/subjects/.

`default` is the demo's embedded patient (made by the same logic as `pleura demo`); any other
name is drawn from the paper's expert cohort (adult males, 1.75 ± 0.08 m, 81 ± 14 kg: see
`sample_subject_spec`) with the seed its number gives (study-p3 → 3).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

from services.demo.stack import pleura_command
from services.study.design import patient_seed


def synthesised(name: str, root: Path) -> Path:
    folder = Path(root) / "subjects" / name
    if name == "default":
        from services.demo.cli import default_patient

        return default_patient(Path(root))
    if not (folder / "captures" / "captures.json").exists():
        print(f"  synthesising patient {name} (seed {patient_seed(name)}) ...", flush=True)
        subprocess.run(
            pleura_command(
                "anatomy", "synth", "--subject", name, "--seed", str(patient_seed(name)),
                "-o", str(folder),
            ),
            check=True,
            stdout=subprocess.DEVNULL,
        )  # fmt: skip
    return folder


def fitted(name: str, folder: Path) -> Path:
    model = Path(folder) / "fitted_model.npz"
    if not model.exists():
        print(f"  fitting patient {name} from its captures ...", flush=True)
        subprocess.run(
            pleura_command(
                "anatomy", "fit", "--input", str(Path(folder) / "captures"), "-o", str(model),
                "--subject", name,
            ),
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )  # fmt: skip
    return model


def served_model(model: Path, out: Path, rib_offset_mm: float, lam: float | None) -> Path:
    """The fitted model, or a copy with the model-error knobs applied (written to `out`)."""
    if not rib_offset_mm and lam is None:
        return Path(model)
    from services.anatomy.model_io import load_model, save_model
    from services.study.model_error import apply_model_error

    return save_model(apply_model_error(load_model(model), rib_offset_mm, lam), out)
