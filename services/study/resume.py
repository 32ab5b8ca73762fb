"""`pleura study --resume`: keep the trials an interrupted study already finished.

A full study runs for hours; a reboot or a Ctrl-C must not cost the trials that ended. The
study saves each trial as it finishes (trials.json, and the trial's exam_result.json), so a
resumed run takes every trial recorded as "ok" whose exam result is on disk and runs the
rest. Trials are reproducible on the lockstep clock, so the mix is the study a single run
would have given. A design that differs from the saved one is refused: its trials would not
belong to the same study.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from services.study.design import StudyDesign, Trial


@dataclass
class Finished:
    record: dict
    result: dict


@dataclass
class Resumed:
    finished: dict[str, Finished]
    prior_wall_s: float
    """Wall time the earlier runs of this study took (added to this run's)."""


def resume(out: Path, design: StudyDesign, trials: list[Trial]) -> Resumed:
    """The finished trials of the study saved in `out` (none when there is no study there)."""
    study_json = out / "study.json"
    if not study_json.exists():
        return Resumed({}, 0.0)
    saved = json.loads(study_json.read_text())
    wanted = json.loads(json.dumps(design.as_dict()))  # tuples as lists, as saved
    before = saved.get("design") or {}
    # A key one side lacks counts as None (no delay, λ as fitted): a study saved before an
    # option existed still resumes under its default.
    changed = sorted(k for k in {*before, *wanted} if before.get(k) != wanted.get(k))
    if changed:
        raise ValueError(
            f"--resume: the study in {out} has another design (differs in "
            f"{', '.join(changed)}); resume it with the same options or use another --out"
        )
    records_path = out / "trials.json"
    records = json.loads(records_path.read_text()) if records_path.exists() else []
    by_id = {t.trial_id: t for t in trials}
    finished: dict[str, Finished] = {}
    for record in records:
        trial = by_id.get(record.get("trial", {}).get("trial_id"))
        if trial is None or record.get("status") != "ok" or record["trial"] != trial.as_dict():
            continue
        result_path = out / record["run_dir"] / "exam_result.json"
        if result_path.exists():
            finished[trial.trial_id] = Finished(record, json.loads(result_path.read_text()))
    return Resumed(finished, float(saved.get("timing", {}).get("wall_s", 0.0)))


def overwrite_warning(out: Path, resuming: bool) -> str | None:
    """What to tell a user who starts a study, without --resume, where one was saved."""
    if resuming or not (Path(out) / "study.json").exists():
        return None
    return (
        f"{out} already holds a study: its trials run again and are overwritten "
        "(stop now and add --resume to keep the finished ones)"
    )
