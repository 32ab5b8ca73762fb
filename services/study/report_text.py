"""report.md from the study's statistics and results. Pure: dicts in, Markdown out."""

from __future__ import annotations

from services.study.results_table import trial_totals
from services.study.study_statistics import MECHANISMS


def _f(x, fmt: str = ".1f") -> str:
    return "–" if x is None else format(x, fmt)


def _ci(ci, fmt: str = ".1f") -> str:
    return "–" if not ci else f"[{format(ci[0], fmt)}, {format(ci[1], fmt)}]"


def comparison_line(name: str, c: dict, unit: str = "s") -> str:
    return (
        f"| {name} | {c['n']} | {_f(c['mean_a'])} ± {_f(c['sd_a'])} | "
        f"{_f(c['mean_b'])} ± {_f(c['sd_b'])} | {_f(c['mean_diff'])} {_ci(c['mean_diff_ci'])} | "
        f"{_f(c['t'], '.2f')} | {_f(c['p'], '.3g')} | {_f(c['shapiro_w'], '.3f')} "
        f"({_f(c['shapiro_p'], '.3g')}) | {_f(c['d_z'], '.2f')} {_ci(c['d_z_ci'], '.2f')} |"
    )


HEADER = (
    "| measure | pairs | baseline mean ± sd | VF mean ± sd | VF − baseline [95 % CI] | t | p "
    "| Shapiro–Wilk W (p) | d_z [95 % CI] |\n|---|---|---|---|---|---|---|---|---|"
)


def trials_table(rows: list[dict]) -> str:
    lines = [
        "| trial | patient | profile | seed | condition | total (s) | failed points "
        "| rib contacts | in shadow (s) | force, 50 ms (N) | impact peak (N) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for t in sorted(trial_totals(rows).values(), key=lambda t: t["trial_id"]):
        lines.append(
            f"| {t['trial_id']} | {t['patient']} | {t['profile']} | {t['seed']} | "
            f"{t['condition']} | {t['total_s']:.1f} | {t['failures']}/{t['points']} | "
            f"{t['rib_contacts']} | {t['time_in_shadow_s']:.1f} | "
            f"{_f(t['quasi_static_force_n'])} | {_f(t['impact_force_n'])} |"
        )
    return "\n".join(lines)


def reach_lines(reach: dict[str, dict[str, float]], points: list[str]) -> list[str]:
    """The exam points of the study that the robot cannot reach (from study.json)."""
    from services.study.reachability import REACH_TOLERANCE_MM

    missed = [
        f"{patient} {name} ({miss:.0f} mm)"
        for patient, by_point in reach.items()
        for name, miss in by_point.items()
        if miss > REACH_TOLERANCE_MM and (not points or name in points)
    ]
    if not missed:
        return ["Every exam point of the study is within the robot's reach.", ""]
    return [
        "Out of the robot's reach with the probe along the skin normal (best IK miss): "
        + ", ".join(missed)
        + ". Trials there fail in both conditions for the set-up's sake.",
        "",
    ]


def report_markdown(
    design: dict, stats: dict, rows: list[dict], timing: dict, reach: dict | None = None
) -> str:
    parts = [
        "# pleura study",
        "",
        f"Design: patients {', '.join(design['patients'])}; conditions "
        f"{', '.join(design['conditions'])}; profiles {', '.join(design['profiles'])}; "
        f"seeds {', '.join(map(str, design['seeds']))}; points "
        f"{', '.join(design['points'])}; rib offset {design.get('rib_offset_mm', 0)} mm; "
        f"λ {design.get('tube_lambda') or 'as fitted'}; delay {design.get('delay') or 'none'}.",
        "Simulated lockstep clock; a missed point counts its budget plus the same again.",
        "",
    ]
    if timing:
        parts += [
            f"Run time: {_f(timing.get('wall_s'), '.0f')} s wall for "
            f"{_f(timing.get('sim_s'), '.0f')} s simulated exam time "
            f"(sim speed-up {_f(timing.get('sim_speedup'), '.2f')}); "
            f"{timing.get('trials_ok', 0)} trials ok, {timing.get('trials_failed', 0)} failed.",
            "",
        ]
    if reach:
        parts += reach_lines(reach, list(design.get("points", [])))
    parts += ["## Trials", "", trials_table(rows), ""]
    for profile, entry in stats["profiles"].items():
        parts += [f"## {profile} operator: baseline vs VF", "", HEADER]
        parts.append(comparison_line("exam total (s)", entry["total_s"]))
        parts.append(comparison_line("failed points", entry["failures"]))
        for measure in MECHANISMS:
            if measure in entry:
                parts.append(comparison_line(measure, entry[measure]))
        for point, c in entry["per_point"].items():
            parts.append(comparison_line(f"{point} (s)", c))
        parts.append("")
        n = entry["total_s"]["n"]
        if n < 3:
            parts += [
                f"With {n} pair(s) the paired t-test needs n ≥ 2 and Shapiro–Wilk n ≥ 3: "
                "dashes mark what cannot be computed.",
                "",
            ]
    parts += [
        "Forces: each point's largest 50 ms mean |F| on any axis (the quasi-static force the "
        "follower's 10 N limit is judged on) and its largest single-cycle |F| (impact peak), "
        "from the recorded follower state at 1 kHz.",
        "",
        "Tests: paired two-sided t-test on VF − baseline (scipy `ttest_rel`), t-based 95 % CI "
        "of the mean difference; Shapiro–Wilk on the paired differences; Cohen's d_z = "
        "mean/sd of the differences, 95 % CI by inverting the noncentral t distribution.",
        "",
    ]
    return "\n".join(parts)
