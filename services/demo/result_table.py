"""The demo's result: one row per exam point, with the force peaks from the recording."""

from __future__ import annotations

from pathlib import Path


def recorded_forces(mcap: Path) -> dict | None:
    """Each point's force peaks from the recording at 1 kHz, or None when it cannot say."""
    from services.recorder.point_forces import read_point_forces

    try:
        return read_point_forces(mcap)
    except (OSError, ValueError) as exc:
        print(f"  no force peaks from {mcap}: {exc}")
        return None


def result_table(result: dict, forces: dict | None = None) -> str:
    """One row per point: what the README's demo section explains. `forces`: point →
    PointForces from the recording (services/recorder/point_forces.py); without them the
    force columns show the exam runner's sampled peak and a dash."""
    header = (
        f"{'point':<16} {'time to valid':>13} {'failed':>6} {'in contact':>10} "
        f"{'in shadow':>9} {'VF activations':>14} {'force 50 ms':>11} {'max force':>9}"
    )
    rows = [header, "-" * len(header)]
    for p in result["points"]:
        ttv = "-" if p["time_to_valid_s"] is None else f"{p['time_to_valid_s']:.1f} s"
        peaks = (forces or {}).get(p["name"])
        held = "-" if peaks is None else f"{peaks.quasi_static_n:.1f} N"
        peak = p["max_force_n"] if peaks is None else peaks.impact_n
        rows.append(
            f"{p['name']:<16} {ttv:>13} {'yes' if p['failed'] else 'no':>6} "
            f"{p['time_in_contact_s']:>8.1f} s {p['time_in_shadow_s']:>7.1f} s "
            f"{p['vf_activations']:>14d} {held:>11} {peak:>7.1f} N"
        )
    rows.append("-" * len(header))
    vf = "on" if result["vf_enabled"] else "off"
    rows.append(
        f"total {result['total_s']:.1f} s (misses count {result['budget_s']:.0f} s + "
        f"{result['miss_penalty_s']:.0f} s), {result['failures']} failed, VF {vf}"
        + (", aborted" if result.get("aborted") else "")
    )
    return "\n".join(rows)
