"""The study's figures from the results table, in the paper's style. Rows in, PNGs out.

- durations: per subject, one bar per condition, stacked per exam point with a colour
  gradient (the paper's Fig. of the expert study), failures hatched;
- mechanisms: rib contacts, time in shadow and the largest quasi-static (50 ms) contact
  force per trial, paired lines between the conditions of each pair.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from services.study.results_table import trial_totals

COLOURS = {"baseline": "Greys", "vf": "Blues"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_durations(rows: list[dict], out_png: Path, profile: str) -> Path:
    plt = _plt()
    rows = [r for r in rows if r["profile"] == profile]
    patients = sorted({r["patient"] for r in rows})
    conditions = [c for c in ("baseline", "vf") if any(r["condition"] == c for r in rows)]
    points = list(dict.fromkeys(r["point"] for r in rows))
    fig, ax = plt.subplots(figsize=(max(5, 1.4 * len(patients) + 2), 4.5))
    width = 0.8 / max(len(conditions), 1)
    for ci, condition in enumerate(conditions):
        cmap = plt.get_cmap(COLOURS.get(condition, "Greens"))
        shades = [cmap(0.35 + 0.55 * i / max(len(points) - 1, 1)) for i in range(len(points))]
        for pi, patient in enumerate(patients):
            trials = sorted(
                {
                    r["trial_id"]
                    for r in rows
                    if r["patient"] == patient and r["condition"] == condition
                }
            )
            if not trials:
                continue
            bottom = 0.0
            for k, point in enumerate(points):
                values = [
                    (r["scored_s"], r["failed"])
                    for r in rows
                    if r["trial_id"] in trials and r["point"] == point
                ]
                if not values:
                    continue
                height = float(np.mean([v for v, _ in values]))
                failed = any(f for _, f in values)
                ax.bar(
                    pi + (ci - (len(conditions) - 1) / 2) * width,
                    height,
                    width * 0.95,
                    bottom=bottom,
                    color=shades[k],
                    edgecolor="black",
                    linewidth=0.5,
                    hatch="//" if failed else None,
                    label=f"{condition}: {point}" if pi == 0 else None,
                )
                bottom += height
    ax.set_xticks(range(len(patients)), patients)
    ax.set_ylabel("exam duration (s; a miss counts budget + penalty)")
    ax.set_title(
        f"Exam duration per subject, {profile} operator\n(hatched: missed point)", fontsize=10
    )
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)
    plt.close(fig)
    return Path(out_png)


MECHANISMS = (
    ("rib_contacts", "rib contacts (frames entering a shadowed contact)"),
    ("time_in_shadow_s", "time in shadow (s)"),
    ("quasi_static_force_n", "largest contact force, 50 ms mean (N)"),
)


def plot_mechanisms(rows: list[dict], out_png: Path, profile: str) -> Path:
    plt = _plt()
    totals = [t for t in trial_totals(rows).values() if t["profile"] == profile]
    pairs: dict[str, dict[str, dict]] = {}
    for t in totals:
        pairs.setdefault(t["pair_id"], {})[t["condition"]] = t
    fig, axes = plt.subplots(1, len(MECHANISMS), figsize=(4 * len(MECHANISMS), 3.8))
    for ax, (measure, label) in zip(axes, MECHANISMS, strict=True):
        for pair in pairs.values():
            have = [c for c in ("baseline", "vf") if c in pair and pair[c][measure] is not None]
            xs = [("baseline", "vf").index(c) for c in have]
            ys = [pair[c][measure] for c in have]
            ax.plot(xs, ys, "o-", color="0.5", alpha=0.7)
        ax.set_xticks([0, 1], ["baseline", "VF"])
        ax.set_xlim(-0.5, 1.5)
        ax.set_title(label, fontsize=9)
    fig.suptitle(f"Mechanisms per trial, {profile} operator (lines join the pairs)")
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)
    plt.close(fig)
    return Path(out_png)
