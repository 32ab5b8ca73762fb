"""The results table: one row per trial × exam point, and what the statistics take from it.
Pure: rows in, rows / strings / arrays out (the CSV text is written by the caller)."""

from __future__ import annotations

import csv
import io
import math
from collections import defaultdict

COLUMNS = (
    "trial_id",
    "pair_id",
    "patient",
    "condition",
    "profile",
    "seed",
    "point",
    "time_to_valid_s",
    "failed",
    "scored_s",
    "time_in_contact_s",
    "time_in_shadow_s",
    "vf_activations",
    "max_force_n",
    "quasi_static_force_n",
    "impact_force_n",
    "rib_contacts",
    "exam_total_s",
    "aborted",
)
"""`max_force_n`: the exam runner's sampled peak. `quasi_static_force_n` (the 50 ms mean) and
`impact_force_n` (one cycle): each point's peaks from the recording at 1 kHz
(services/recorder/point_forces.py), empty where a trial has no recording."""
_FLOATS = {
    "time_to_valid_s",
    "scored_s",
    "time_in_contact_s",
    "time_in_shadow_s",
    "max_force_n",
    "quasi_static_force_n",
    "impact_force_n",
    "exam_total_s",
}
_INTS = {"seed", "vf_activations", "rib_contacts"}
_BOOLS = {"failed", "aborted"}


def trial_rows(trial: dict, result: dict) -> list[dict]:
    """Rows of one trial (`Trial.as_dict()`) from its ExamResult (a dict)."""
    rows = []
    for p in result["points"]:
        rows.append(
            {
                "trial_id": trial["trial_id"],
                "pair_id": trial["pair_id"],
                "patient": trial["patient"],
                "condition": trial["condition"],
                "profile": trial["profile"],
                "seed": int(trial["seed"]),
                "point": p["name"],
                "time_to_valid_s": p.get("time_to_valid_s"),
                "failed": bool(p["failed"]),
                "scored_s": float(p["scored_s"]),
                "time_in_contact_s": float(p.get("time_in_contact_s", 0.0)),
                "time_in_shadow_s": float(p.get("time_in_shadow_s", 0.0)),
                "vf_activations": int(p.get("vf_activations", 0)),
                "max_force_n": float(p.get("max_force_n", 0.0)),
                "quasi_static_force_n": None,
                "impact_force_n": None,
                "rib_contacts": int(p.get("rib_contacts", 0)),
                "exam_total_s": float(result["total_s"]),
                "aborted": bool(result.get("aborted", False)),
            }
        )
    return rows


def to_csv(rows: list[dict]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in COLUMNS})
    return buffer.getvalue()


def from_csv(text: str) -> list[dict]:
    rows = []
    for raw in csv.DictReader(io.StringIO(text)):
        row: dict = {}
        for key in COLUMNS:
            value = raw.get(key, "")
            if key in _FLOATS:
                row[key] = None if value == "" else float(value)
            elif key in _INTS:
                row[key] = int(value)
            elif key in _BOOLS:
                row[key] = value == "True"
            else:
                row[key] = value
        rows.append(row)
    return rows


def trial_totals(rows: list[dict]) -> dict[str, dict]:
    """Per trial: the exam's total (sum of the points' scored times), failures and the
    mechanism figures summed over the points (max for the force)."""
    out: dict[str, dict] = {}
    for row in rows:
        t = out.setdefault(
            row["trial_id"],
            {
                "trial_id": row["trial_id"],
                "pair_id": row["pair_id"],
                "patient": row["patient"],
                "condition": row["condition"],
                "profile": row["profile"],
                "seed": row["seed"],
                "total_s": 0.0,
                "failures": 0,
                "time_in_contact_s": 0.0,
                "time_in_shadow_s": 0.0,
                "vf_activations": 0,
                "rib_contacts": 0,
                "max_force_n": 0.0,
                "quasi_static_force_n": None,
                "impact_force_n": None,
                "points": 0,
            },
        )
        t["total_s"] += row["scored_s"]
        t["failures"] += int(row["failed"])
        t["time_in_contact_s"] += row["time_in_contact_s"]
        t["time_in_shadow_s"] += row["time_in_shadow_s"]
        t["vf_activations"] += row["vf_activations"]
        t["rib_contacts"] += row["rib_contacts"]
        t["max_force_n"] = max(t["max_force_n"], row["max_force_n"])
        for peak in ("quasi_static_force_n", "impact_force_n"):
            if row.get(peak) is not None:
                t[peak] = max(t[peak] or 0.0, row[peak])
        t["points"] += 1
    return out


def paired(
    rows: list[dict], measure: str, a: str, b: str, profile: str, point: str | None = None
) -> tuple[list[str], list[float], list[float]]:
    """Pair ids and the values of `measure` under conditions a and b, for pairs that have
    both (a value left empty counts as missing). `point` None: per-trial totals
    (`trial_totals`); else that point's row."""
    values: dict[str, dict[str, float]] = defaultdict(dict)
    if point is None:
        for t in trial_totals(rows).values():
            if t["profile"] == profile and t[measure] is not None:
                values[t["pair_id"]][t["condition"]] = float(t[measure])
    else:
        for row in rows:
            if row["profile"] == profile and row["point"] == point and row[measure] is not None:
                values[row["pair_id"]][row["condition"]] = float(row[measure])
    ids = sorted(k for k, v in values.items() if a in v and b in v)
    return ids, [values[k][a] for k in ids], [values[k][b] for k in ids]


def all_finite(rows: list[dict], column: str) -> bool:
    return all(r[column] is not None and math.isfinite(r[column]) for r in rows)
