"""Benchmark of the anatomy fit on synthetic subjects drawn like the paper's cohort:
`run(n_subjects=6, baseline_subjects=2) -> dict` (the CLI wires it and prints the JSON).

For each subject (adult male, 1.75 ± 0.08 m, 81 ± 14 kg, own rib variation, two noisy and
miscalibrated virtual RGB-D cameras): fit time with a warm model, from captures to
AnatomyModel (whole pipeline); skin error as the two-sided mean and p95 distance between the
fitted skin and the ground-truth torso surface; rib centre-line error (ribs 1–5, both sides,
robot base frame, so calibration error counts); ND / NRBB / NLBB errors; the smallest free gap
between tubes at the exam points. On the first `baseline_subjects` the authors' recipe
(stages and iteration counts of the design, dense Chamfer) runs too, for time and error side by
side. Timings are wall-clock on whatever machine runs it (fits share the machine's cores).
"""

from __future__ import annotations

import json
import statistics
import time
from typing import Any

import numpy as np

from services.anatomy.fit.anny_body_model import load_anny_body_model
from services.anatomy.fit.body_fit import FitConfig
from services.anatomy.fit.fit_evaluation import evaluate_fit
from services.anatomy.fit.fit_pipeline import configure_torch_threads, fit_anatomy
from services.anatomy.synthetic.synthetic_subject import sample_subject
from services.anatomy.synthetic.virtual_capture import capture_subject

BENCH_SEED_BASE = 1000
PAPER_ANTHROPOMETRIC_ERR_CM = {"nd": 4.0, "nrbb": 3.0, "nlbb": 2.0}


def _one_fit(model, truth, captures, config: FitConfig) -> dict[str, Any]:
    started = time.perf_counter()
    outcome = fit_anatomy(captures, truth.spec.subject_id, model, config)
    seconds = time.perf_counter() - started
    errors = evaluate_fit(truth.geometry, outcome.geometry)
    return {
        "fit_s": seconds,
        **errors,
        "gap_min_mm": 1000.0 * outcome.model.fit_metrics["gap_min_m"],
        "chamfer_mm": outcome.model.fit_metrics["chamfer_mm"],
        "stages": outcome.body_fit.report_lines(),
    }


def run(
    n_subjects: int = 6,
    baseline_subjects: int = 2,
    baseline_iteration_scale: float = 1.0,
    progress: bool = False,
) -> dict[str, Any]:
    configure_torch_threads()
    model = load_anny_body_model()
    subjects = []
    for i in range(n_subjects):
        seed = BENCH_SEED_BASE + i
        truth = sample_subject(model, f"bench{i}", seed)
        captures = capture_subject(truth.skin_vertices, truth.skin_faces, seed).captures
        if i == 0:  # warm-up: the model is warm in a running service
            fit_anatomy(captures, "warmup", model, FitConfig(iteration_scale=0.05, progress=False))
        entry: dict[str, Any] = {
            "subject": truth.spec.subject_id,
            "stature_m": truth.spec.stature_m,
            "mass_kg": truth.spec.mass_kg,
            "fast": _one_fit(model, truth, captures, FitConfig(progress=progress)),
        }
        if i < baseline_subjects:
            config = FitConfig(
                mode="baseline", iteration_scale=baseline_iteration_scale, progress=progress
            )
            entry["baseline"] = _one_fit(model, truth, captures, config)
        subjects.append(entry)
    fast = [s["fast"] for s in subjects]
    baseline = [s["baseline"] for s in subjects if "baseline" in s]
    fit_s_median = statistics.median(f["fit_s"] for f in fast)
    baseline_median = statistics.median(b["fit_s"] for b in baseline) if baseline else float("nan")
    summary = {
        "fit_s_median": fit_s_median,
        "baseline_fit_s_median": baseline_median,
        "speedup": baseline_median / fit_s_median if baseline else float("nan"),
        "skin_err_mm_mean": float(np.mean([f["skin_err_mm_mean"] for f in fast])),
        "rib_err_mm_mean": float(np.mean([f["rib_err_mm"] for f in fast])),
        "nd_err_cm_mean": float(np.mean([f["nd_err_cm"] for f in fast])),
        "nrbb_err_cm_mean": float(np.mean([f["nrbb_err_cm"] for f in fast])),
        "nlbb_err_cm_mean": float(np.mean([f["nlbb_err_cm"] for f in fast])),
    }
    details = {
        "skin_err_mm_p95_mean": float(np.mean([f["skin_err_mm_p95"] for f in fast])),
        "skin_err_anterior_mm_mean": float(np.mean([f["skin_err_anterior_mm_mean"] for f in fast])),
        "gap_min_mm": float(min(f["gap_min_mm"] for f in fast)),
        "baseline_skin_err_mm_mean": float(np.mean([b["skin_err_mm_mean"] for b in baseline]))
        if baseline
        else float("nan"),
        "baseline_rib_err_mm_mean": float(np.mean([b["rib_err_mm"] for b in baseline]))
        if baseline
        else float("nan"),
        "baseline_iteration_scale": baseline_iteration_scale,
        "paper_anthropometric_err_cm": PAPER_ANTHROPOMETRIC_ERR_CM,
        "subjects": subjects,
    }
    return {**summary, "details": details}


def main() -> None:
    result = run()
    summary = {k: v for k, v in result.items() if k != "details"}
    print(json.dumps(result["details"], indent=1, default=float))
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
