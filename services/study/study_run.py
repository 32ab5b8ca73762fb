"""`pleura study`: the patients made and fitted once, then every trial of the design on the
lockstep clock (in parallel where `jobs` > 1), saved as it finishes, then the report. With
`resume`, the trials an earlier run of the same study finished are kept (resume.py)."""

from __future__ import annotations

import json
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from services.study.design import StudyDesign, Trial
from services.study.patients import fitted, served_model, synthesised
from services.study.reachability import exam_point_reach, out_of_reach
from services.study.recorded_forces import fill_recorded_forces
from services.study.results_table import to_csv, trial_rows
from services.study.resume import resume as finished_trials
from services.study.trial_run import (
    LOCKSTEP_LOOKAHEAD,
    LOCKSTEP_QUANTUM,
    run_trial,
    trial_rt_priority,
)


def run_study(
    design: StudyDesign,
    out: Path,
    subjects_root: Path,
    jobs: int = 1,
    budget_s: float = 120.0,
    resume: bool = False,
) -> dict:
    out = Path(out)
    trials = design.trials()
    earlier = finished_trials(out, design, trials) if resume else None
    out.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    models: dict[str, tuple[Path, Path]] = {}
    reach: dict[str, dict[str, float]] = {}
    for patient in design.patients:
        folder = synthesised(patient, subjects_root)
        reach[patient] = exam_point_reach(folder)
        for name in out_of_reach(reach[patient]):
            if not design.points or name in design.points:
                print(
                    f"  warning: {patient}'s {name} is out of the robot's reach with the probe "
                    f"along the skin normal (missed by {reach[patient][name]:.0f} mm): its "
                    "trials there fail in both conditions",
                    flush=True,
                )
        model = served_model(
            fitted(patient, folder),
            out / "models" / f"{patient}.npz",
            design.rib_offset_mm,
            design.tube_lambda,
        )
        models[patient] = (folder.resolve(), model.resolve())
    prepared_s = time.monotonic() - started
    records: dict[str, dict] = {}
    rows_by_trial: dict[str, list[dict]] = {}
    prior_wall_s = 0.0
    if earlier is not None:
        prior_wall_s = earlier.prior_wall_s
        for trial_id, done in earlier.finished.items():
            records[trial_id] = done.record
            rows_by_trial[trial_id] = trial_rows(done.record["trial"], done.result)
            fill_recorded_forces(rows_by_trial[trial_id], out, {trial_id: done.record["run_dir"]})
        if earlier.finished:
            print(f"  resuming: {len(earlier.finished)} of {len(trials)} trials kept", flush=True)
    saved = (out, design, trials, records, rows_by_trial, started, prepared_s, reach, prior_wall_s)
    saving = threading.Lock()

    def one(trial: Trial) -> None:
        subject, model = models[trial.patient]
        run_dir = Path("trials") / trial.trial_id
        print(f"  trial {trial.trial_id} ...", flush=True)
        run = None
        for _ in range(2):
            run = run_trial(
                out / run_dir,
                f"study-{trial.trial_id}",
                subject=subject,
                model=model,
                vf=trial.vf,
                profile=trial.profile,
                seed=trial.seed,
                points=design.points,
                delay=design.delay,
                budget_s=budget_s,
                quantum=design.extra.get("lockstep_quantum", LOCKSTEP_QUANTUM),
                lookahead=design.extra.get("lockstep_lookahead", LOCKSTEP_LOOKAHEAD),
                rt_priority=trial_rt_priority(jobs),
            )
            if run.result is not None or not (run.wall_s == 0 or "stalled" in (run.error or "")):
                break  # retried: a stack that did not come up, a lockstep stall
        assert run is not None
        record = {
            "trial": trial.as_dict(),
            "status": "ok" if run.result is not None else "failed",
            "error": run.error,
            "sim_s": run.sim_s,
            "wall_s": run.wall_s,
            "sim_speedup": run.speedup,
            "cpu_pct": run.cpu_pct,
            "run_dir": str(run_dir),
            "subject": str(subject),
            "model": str(model),
        }
        rows = None
        if run.result is not None:
            rows = trial_rows(trial.as_dict(), run.result)
            fill_recorded_forces(rows, out, {trial.trial_id: str(run_dir)})
            total = run.result["total_s"]
            print(
                f"  trial {trial.trial_id}: total {total:.1f} s, {run.sim_s:.0f} s simulated "
                f"in {run.wall_s:.0f} s",
                flush=True,
            )
        else:
            print(f"  trial {trial.trial_id} failed: {run.error}", flush=True)
        with saving:  # trials finishing together (--jobs) save one after the other
            records[trial.trial_id] = record
            if rows is not None:
                rows_by_trial[trial.trial_id] = rows
            save_study(*saved)
            done.append(time.monotonic())
            print(f"  {progress(len(done), len(to_run), done[-1] - trials_started)}", flush=True)

    to_run = [t for t in trials if t.trial_id not in records]
    done: list[float] = []
    trials_started = time.monotonic()
    with ThreadPoolExecutor(max(1, jobs)) as pool:
        list(pool.map(one, to_run))
    return save_study(*saved)


def progress(done: int, total: int, elapsed_s: float) -> str:
    """ "7/24 trials done, 28 min so far, about 60 min to go" (from the mean trial so far)."""
    left = (total - done) * elapsed_s / done if done else None
    eta = "" if left is None or done == total else f", about {left / 60:.0f} min to go"
    return f"{done}/{total} trials done, {elapsed_s / 60:.0f} min so far{eta}"


def save_study(
    out, design, trials, records, rows_by_trial, started, prepared_s, reach, prior_wall_s
) -> dict:
    """Write the study's state to `out` (study.json with its timing, trials.json,
    results.csv), each file whole or not at all; returns the timing."""
    ok = [r for r in records.values() if r["status"] == "ok"]
    sim_s = sum(r["sim_s"] for r in ok)
    trial_wall = sum(r["wall_s"] for r in ok)
    timing = {
        "wall_s": prior_wall_s + time.monotonic() - started,
        "prepare_s": prepared_s,
        "sim_s": sim_s,
        "sim_speedup": sim_s / trial_wall if trial_wall > 0 else None,
        "trials_ok": len(ok),
        "trials_failed": len(records) - len(ok),
    }
    ordered = [records[t.trial_id] for t in trials if t.trial_id in records]
    rows = [row for t in trials for row in rows_by_trial.get(t.trial_id, [])]
    study = {"design": design.as_dict(), "timing": timing, "reach_miss_mm": reach}
    _write(out / "study.json", json.dumps(study, indent=2))
    _write(out / "trials.json", json.dumps(ordered, indent=2))
    _write(out / "results.csv", to_csv(rows))
    return timing


def _write(path: Path, text: str) -> None:
    """Whole or not at all: a study killed mid-write must still resume."""
    part = path.with_name(path.name + ".part")
    part.write_text(text)
    os.replace(part, path)
