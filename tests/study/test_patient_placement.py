"""A patient the robot cannot reach is stood closer, 1 cm at a time, as a technician would."""

from __future__ import annotations

import json
from pathlib import Path

from services.study import patients


def test_an_unreachable_patient_is_stood_closer_until_the_robot_reaches_it(
    tmp_path: Path, monkeypatch
) -> None:
    placed: list[float] = []

    def synth(name: str, folder: Path, closer_m: float) -> None:
        placed.append(closer_m)

    def reach(folder: Path) -> dict[str, float]:
        # out of reach by 24 mm at the drawn place, 10 mm less per centimetre closer
        return {"right_ics2_mcl": max(0.0, 24.0 - 1000.0 * placed[-1]), "left_ics2_mcl": 0.0}

    monkeypatch.setattr(patients, "synthesise", synth)
    monkeypatch.setattr(patients, "exam_point_reach", reach)
    (tmp_path / "subjects" / "study-p9").mkdir(parents=True)
    folder = patients.synthesised("study-p9", tmp_path)
    assert placed == [0.0, 0.01, 0.02]  # 24 mm, 14 mm, then 4 mm: within the 5 mm tolerance
    record = json.loads((folder / "placement.json").read_text())
    assert record == {"closer_m": 0.02, "out_of_reach": []}


def test_the_placement_gives_up_after_8_cm_and_says_what_stays_out_of_reach(
    tmp_path: Path, monkeypatch
) -> None:
    placed: list[float] = []
    monkeypatch.setattr(patients, "synthesise", lambda name, folder, closer: placed.append(closer))
    monkeypatch.setattr(patients, "exam_point_reach", lambda folder: {"left_ics2_mcl": 90.0})
    (tmp_path / "subjects" / "study-p9").mkdir(parents=True)
    folder = patients.synthesised("study-p9", tmp_path)
    assert placed[-1] == 0.08 and len(placed) == 9
    assert json.loads((folder / "placement.json").read_text())["out_of_reach"] == ["left_ics2_mcl"]
