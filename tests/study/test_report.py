"""`pleura report` on a small saved results folder: tables, statistics, figures, no simulation."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from scipy import stats

from services.cli import main
from services.study.design import StudyDesign
from services.study.results_table import from_csv, to_csv, trial_rows

POINTS = ("right_ics2_mcl", "left_ics2_mcl")
TIMES = {  # patient: (baseline per point, vf per point); None = missed
    "study-p1": ((30.0, None), (20.0, 25.0)),
    "study-p2": ((45.0, 60.0), (22.0, 40.0)),
    "study-p3": ((80.0, 35.0), (70.0, 20.0)),
}


def _result(times, vf: bool) -> dict:
    points = []
    for name, t in zip(POINTS, times, strict=True):
        points.append(
            {
                "name": name, "started_s": 0.0, "time_to_valid_s": t, "failed": t is None,
                "scored_s": 240.0 if t is None else t, "time_in_contact_s": 10.0,
                "time_in_shadow_s": 2.0 if vf else 4.0, "vf_activations": 3 if vf else 0,
                "max_force_n": 5.0, "rib_contacts": 1 if vf else 3,
            }
        )  # fmt: skip
    total = sum(p["scored_s"] for p in points)
    return {"points": points, "total_s": total, "vf_enabled": vf, "aborted": False}


@pytest.fixture
def results_dir(tmp_path: Path) -> Path:
    design = StudyDesign(patients=tuple(TIMES), profiles=("expert",), points=POINTS)
    rows, trials = [], []
    for trial in design.trials():
        base, vf = TIMES[trial.patient]
        result = _result(vf if trial.condition == "vf" else base, trial.condition == "vf")
        rows += trial_rows(trial.as_dict(), result)
        trials.append({"trial": trial.as_dict(), "status": "ok", "run_dir": "none"})
    (tmp_path / "results.csv").write_text(to_csv(rows))
    (tmp_path / "trials.json").write_text(json.dumps(trials))
    study = {"design": design.as_dict(), "timing": {"wall_s": 1.0, "sim_s": 2.0}}
    (tmp_path / "study.json").write_text(json.dumps(study))
    return tmp_path


def test_report_regenerates_stats_tables_and_figures(results_dir: Path, capsys):
    assert main(["report", str(results_dir), "--no-trial-figures"]) == 0
    s = json.loads((results_dir / "stats.json").read_text())
    total = s["profiles"]["expert"]["total_s"]
    base = [30 + 240, 45 + 60, 80 + 35]
    vf = [20 + 25, 22 + 40, 70 + 20]
    assert total["a"] == base and total["b"] == vf  # pairs sorted by id: p1, p2, p3
    assert total["t"] == pytest.approx(stats.ttest_rel(vf, base).statistic)
    assert total["shapiro_w"] is not None
    assert set(s["profiles"]["expert"]["per_point"]) == set(POINTS)
    report = (results_dir / "report.md").read_text()
    assert "baseline vs VF" in report and "study-p2-expert-s1-vf" in report
    for name in ("durations_expert.png", "mechanisms_expert.png"):
        assert (results_dir / "figures" / name).stat().st_size > 10_000
    assert "pleura study" in capsys.readouterr().out


def test_the_csv_round_trips(results_dir: Path):
    rows = from_csv((results_dir / "results.csv").read_text())
    assert len(rows) == 3 * 2 * 2
    missed = [r for r in rows if r["failed"]]
    assert len(missed) == 1 and missed[0]["time_to_valid_s"] is None
    assert to_csv(rows) == (results_dir / "results.csv").read_text()


def test_report_refuses_a_folder_without_results(tmp_path: Path):
    assert main(["report", str(tmp_path)]) == 2


def test_study_refuses_a_bad_delay_and_a_lookahead_short_of_the_quantum(capsys):
    assert main(["study", "--patients", "1", "--delay", "fifty"]) == 2
    assert "--delay" in capsys.readouterr().err
    assert main(["study", "--patients", "1", "--lockstep-quantum", "8",
                 "--lockstep-lookahead", "4"]) == 2  # fmt: skip
    assert "--lockstep-lookahead" in capsys.readouterr().err
