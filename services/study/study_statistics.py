"""What the study concludes from its results table: per operator profile, baseline against
VF on the exam's total time (the paper's comparison), on failures and per point where there
are at least two pairs. Pure: rows in, a JSON-ready dict out."""

from __future__ import annotations

from services.study.results_table import paired, trial_totals
from services.study.statistics import paired_comparison

A, B = "baseline", "vf"
MECHANISMS = ("rib_contacts", "time_in_shadow_s", "quasi_static_force_n", "impact_force_n")
"""Compared per pair beside the time: the forces are the recorded peaks (results_table.py)."""


def study_statistics(rows: list[dict]) -> dict:
    profiles = sorted({r["profile"] for r in rows})
    points = list(dict.fromkeys(r["point"] for r in rows))
    out: dict = {"comparison": f"{B} − {A} (negative: VF shorter)", "profiles": {}}
    for profile in profiles:
        ids, a, b = paired(rows, "total_s", A, B, profile)
        entry = {"pairs": ids, "total_s": {**paired_comparison(a, b), "a": a, "b": b}}
        _, fa, fb = paired(rows, "failures", A, B, profile)
        entry["failures"] = paired_comparison(fa, fb)
        for measure in MECHANISMS:
            _, ma, mb = paired(rows, measure, A, B, profile)
            entry[measure] = paired_comparison(ma, mb)
        entry["per_point"] = {}
        for point in points:
            _, pa, pb = paired(rows, "scored_s", A, B, profile, point)
            if len(pa) >= 2:
                entry["per_point"][point] = paired_comparison(pa, pb)
        out["profiles"][profile] = entry
    totals = trial_totals(rows)
    out["trials"] = len(totals)
    out["aborted_trials"] = sorted({r["trial_id"] for r in rows if r["aborted"]})
    return out
