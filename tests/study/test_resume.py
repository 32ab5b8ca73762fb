"""`pleura study --resume`: which saved trials an interrupted study keeps, from the files the
study itself writes (study_run.save_study and exam_result.json)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from services.study import study_run
from services.study.design import StudyDesign
from services.study.results_table import trial_rows
from services.study.resume import overwrite_warning, resume


def _result(total_s: float) -> dict:
    point = {
        "name": "right_ics2_mcl",
        "started_s": 0.0,
        "time_to_valid_s": total_s,
        "failed": False,
        "scored_s": total_s,
        "time_in_contact_s": 2.0,
        "time_in_shadow_s": 0.0,
        "vf_activations": 1,
        "max_force_n": 3.3,
        "rib_contacts": 0,
    }
    return {"points": [point], "total_s": total_s, "failures": 0, "aborted": False}


def _saved_study(out: Path, design: StudyDesign, statuses: dict[str, str]) -> None:
    """A study folder as `run_study` leaves it after the trials in `statuses` ended."""
    trials = design.trials()
    records, rows = {}, {}
    for k, trial in enumerate(trials):
        status = statuses.get(trial.trial_id)
        if status is None:
            continue
        run_dir = Path("trials") / trial.trial_id
        records[trial.trial_id] = {
            "trial": trial.as_dict(),
            "status": status,
            "error": None,
            "sim_s": 10.0,
            "wall_s": 8.0,
            "run_dir": str(run_dir),
        }
        if status == "ok":
            (out / run_dir).mkdir(parents=True)
            result = _result(10.0 + k)
            (out / run_dir / "exam_result.json").write_text(json.dumps(result))
            rows[trial.trial_id] = trial_rows(trial.as_dict(), result)
    out.mkdir(parents=True, exist_ok=True)
    started = time.monotonic() - 100.0
    study_run.save_study(out, design, trials, records, rows, started, 1.0, {}, 0.0)


DESIGN = StudyDesign(patients=("study-p1", "study-p2"), points=("right_ics2_mcl",))


def test_only_finished_trials_with_their_result_on_disk_are_kept(tmp_path: Path):
    ids = [t.trial_id for t in DESIGN.trials()]
    _saved_study(tmp_path, DESIGN, {ids[0]: "ok", ids[1]: "failed", ids[2]: "ok"})
    (tmp_path / "trials" / ids[2] / "exam_result.json").unlink()  # killed while it was written
    resumed = resume(tmp_path, DESIGN, DESIGN.trials())
    assert set(resumed.finished) == {ids[0]}
    kept = resumed.finished[ids[0]]
    assert kept.result["total_s"] == 10.0 and kept.record["trial"]["trial_id"] == ids[0]
    assert resumed.prior_wall_s == pytest.approx(100.0, abs=5.0)


def test_a_folder_without_a_study_resumes_nothing(tmp_path: Path):
    resumed = resume(tmp_path / "new", DESIGN, DESIGN.trials())
    assert resumed.finished == {} and resumed.prior_wall_s == 0.0


def test_another_design_is_refused_naming_what_differs(tmp_path: Path):
    _saved_study(tmp_path, DESIGN, {DESIGN.trials()[0].trial_id: "ok"})
    other = StudyDesign(patients=DESIGN.patients, points=("left_ics4_mcl",), delay="50ms")
    with pytest.raises(ValueError, match=r"differs in delay, points"):
        resume(tmp_path, other, other.trials())


def test_a_saved_design_without_an_option_resumes_under_its_default(tmp_path: Path):
    _saved_study(tmp_path, DESIGN, {DESIGN.trials()[0].trial_id: "ok"})
    saved = json.loads((tmp_path / "study.json").read_text())
    del saved["design"]["delay"]  # written before --delay existed
    (tmp_path / "study.json").write_text(json.dumps(saved))
    assert len(resume(tmp_path, DESIGN, DESIGN.trials()).finished) == 1


def test_starting_over_a_saved_study_without_resume_is_warned(tmp_path: Path):
    assert overwrite_warning(tmp_path, resuming=False) is None  # nothing saved there
    _saved_study(tmp_path, DESIGN, {DESIGN.trials()[0].trial_id: "ok"})
    assert "--resume" in overwrite_warning(tmp_path, resuming=False)
    assert overwrite_warning(tmp_path, resuming=True) is None
