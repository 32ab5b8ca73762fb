"""Fill the results table's force peaks from the trials' recordings (point_forces.py).

Done after each trial by the study, and by `pleura report` for rows still without them (a
study saved before the columns existed), so the figures never depend on where the exam
runner happened to sample a rib impact.
"""

from __future__ import annotations

from pathlib import Path

from services.recorder.point_forces import read_point_forces

PEAKS = ("quasi_static_force_n", "impact_force_n")


def fill_recorded_forces(rows: list[dict], results: Path, run_dirs: dict[str, str]) -> int:
    """Set the peaks of every row that lacks them and whose trial (`run_dirs`: trial id →
    folder under `results`) has a readable trial.mcap; returns how many rows were filled."""
    filled = 0
    by_trial: dict[str, list[dict]] = {}
    for row in rows:
        if any(row.get(k) is None for k in PEAKS):
            by_trial.setdefault(row["trial_id"], []).append(row)
    for trial_id, trial_rows in by_trial.items():
        mcap = Path(results) / run_dirs.get(trial_id, f"trials/{trial_id}") / "trial.mcap"
        if not mcap.exists():
            continue
        try:
            forces = read_point_forces(mcap)
        except Exception as exc:  # a figure, never a reason to stop a study or its report
            print(f"  {mcap}: no force peaks ({type(exc).__name__}: {exc})", flush=True)
            continue
        for row in trial_rows:
            peaks = forces.get(row["point"])
            if peaks is not None:
                row["quasi_static_force_n"] = peaks.quasi_static_n
                row["impact_force_n"] = peaks.impact_n
                filled += 1
    return filled
