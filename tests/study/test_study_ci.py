"""A CI-sized study as a test: one patient (the default one), one point, both conditions,
every site a process on the lockstep clock; then its results table, stats and report."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest
from pleura_testing import pleura_argv

from services.study.results_table import from_csv


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_a_one_point_study_runs_both_conditions(tmp_path: Path, default_patient_root: Path):
    out = tmp_path / "study"
    argv = pleura_argv(
        "study", "--patient-names", "default", "--points", "R2", "--profiles", "expert",
        "--out", str(out), "--subjects-root", str(default_patient_root),
    )  # fmt: skip
    done = subprocess.run(argv, capture_output=True, text=True, cwd=tmp_path, timeout=1700)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    rows = from_csv((out / "results.csv").read_text())
    assert {r["condition"] for r in rows} == {"baseline", "vf"}
    assert len(rows) == 2 and {r["point"] for r in rows} == {"right_ics2_mcl"}
    assert len({r["pair_id"] for r in rows}) == 1  # paired by seed
    for r in rows:
        assert math.isfinite(r["scored_s"]) and 0 < r["scored_s"] <= 240.0
        assert (out / "trials" / r["trial_id"] / "trial.mcap").stat().st_size > 0
        # the recorded peaks: the quasi-static force within the follower's 10 N limit
        assert 0 < r["quasi_static_force_n"] <= 10.0
        assert r["impact_force_n"] >= r["quasi_static_force_n"]
    stats = json.loads((out / "stats.json").read_text())
    assert stats["profiles"]["expert"]["total_s"]["n"] == 1
    assert (out / "report.md").read_text().startswith("# pleura study")
    assert (out / "figures" / "durations_expert.png").exists()
    timing = json.loads((out / "study.json").read_text())["timing"]
    assert timing["trials_ok"] == 2 and timing["sim_speedup"] > 0

    # Resumed, the finished study runs no trial again and gives the same table.
    table = (out / "results.csv").read_text()
    mcaps = {p: p.stat().st_mtime_ns for p in out.glob("trials/*/trial.mcap")}
    again = subprocess.run([*argv, "--resume"], capture_output=True, text=True, cwd=tmp_path,
                           timeout=600)  # fmt: skip
    assert again.returncode == 0, again.stdout[-4000:] + again.stderr[-4000:]
    assert "resuming: 2 of 2 trials kept" in again.stdout
    assert (out / "results.csv").read_text() == table
    assert {p: p.stat().st_mtime_ns for p in out.glob("trials/*/trial.mcap")} == mcaps
    assert json.loads((out / "study.json").read_text())["timing"]["wall_s"] > timing["wall_s"]
