"""Patients on disk: the embedded default synthesised once, a patient fitted once.

The demo, the study and the benches share them (under OUT/subjects/NAME).
"""

from __future__ import annotations

from pathlib import Path

from services.anatomy.service.commands import fit, synth
from services.anatomy.synthetic.default_patient import DEFAULT_SUBJECT_ID


def default_patient(out: Path) -> Path:
    """The default patient's ground truth and captures (made once, then reused)."""
    folder = Path(out) / "subjects" / DEFAULT_SUBJECT_ID
    if not (folder / "captures" / "captures.json").exists():
        print("  synthesising the default patient (first run only) ...", flush=True)
        synth(DEFAULT_SUBJECT_ID, None, folder)
    return folder


def fitted_model(folder: Path, subject_id: str = DEFAULT_SUBJECT_ID) -> Path:
    """The fitted model of the patient in `folder`, fitted once from its captures and kept
    beside them (fitted_model.npz)."""
    model = Path(folder) / "fitted_model.npz"
    if not model.exists():
        print(f"  fitting patient {subject_id} from its captures ...", flush=True)
        fit(Path(folder) / "captures", model, subject_id=subject_id, progress=False)
    return model
