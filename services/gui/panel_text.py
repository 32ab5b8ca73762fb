"""The panels' text: VF, link quality and RTT, force, ultrasound validity, exam progress.

Plain functions of the newest messages, so the values a browser shows are testable here.
"""

from __future__ import annotations

import math

import numpy as np

from schemas import FollowerState, LinkStatistics, UltrasoundFrame, VFStatus
from services.gui.exam_progress import ExamProgress

VALID_VISIBLE_FRACTION = 0.8
"""The pleural line must be visible over about 80 % of the image width (the exam's rule)."""


def vf_text(vf: VFStatus | None) -> str:
    if vf is None:
        return "VF: no status"
    if not vf.enabled:
        return "VF: OFF"
    active = []
    if vf.position_active:
        active.append("position (ribs " + ",".join(str(r) for r in vf.active_ribs) + ")")
    if vf.orientation_active:
        active.append("cones " + "".join("xyz"[i] for i in vf.active_cones if 0 <= i < 3))
    return "VF: ON — " + (", ".join(active) if active else "no constraint active")


def rtt_us(leader_stats: LinkStatistics | None, state_key: str) -> tuple[float, float] | None:
    """The leader's RTT p50/p99 (µs) over its last window, as its link statistics report it."""
    if leader_stats is None:
        return None
    for stream in leader_stats.streams:
        if stream.key == state_key and stream.rtt_us_p50 is not None:
            return stream.rtt_us_p50, stream.rtt_us_p99 or stream.rtt_us_p50
    return None


class MissRate:
    """The follower's deadline misses over the last statistics window (not since start)."""

    def __init__(self) -> None:
        self._last: tuple[int, int] | None = None
        self.percent: float | None = None

    def add(self, stats: LinkStatistics) -> None:
        now = (stats.loop_cycles, stats.loop_deadline_misses)
        if self._last is not None and now[0] > self._last[0]:
            self.percent = 100.0 * max(0, now[1] - self._last[1]) / (now[0] - self._last[0])
        self._last = now


def link_text(
    state: FollowerState | None, rtt: tuple[float, float] | None, miss_pct: float | None = None
) -> str:
    quality = state.link_quality if state is not None else "no follower state"
    mode = state.mode if state is not None else "-"
    parts = [f"link: {quality}", f"mode: {mode}"]
    parts.append(f"RTT {rtt[0] / 1e3:.1f} ms (p99 {rtt[1] / 1e3:.1f})" if rtt else "RTT: -")
    if miss_pct is not None:
        parts.append(f"follower misses {miss_pct:.2f} % (last s)")
    return " | ".join(parts)


def force_text(state: FollowerState | None) -> str:
    if state is None:
        return "force: -"
    f = np.asarray(state.wrench[:3], float)
    return f"force {np.linalg.norm(f):4.1f} N  (x {f[0]:+.1f}, y {f[1]:+.1f}, z {f[2]:+.1f})"


def ultrasound_text(frame: UltrasoundFrame | None) -> str:
    if frame is None:
        return "ultrasound: no frame"
    if not frame.in_contact:
        return "ultrasound: no contact"
    tilt = math.degrees(frame.pleura_tilt_rad)
    verdict = "VALID" if frame.valid else "not valid"
    return (
        f"ultrasound: pleura {100 * frame.pleura_visible_fraction:.0f} % visible, "
        f"tilt {tilt:+.1f}° — {verdict}"
    )


def validity_gauge(frame: UltrasoundFrame | None) -> float:
    """0–100: visible fraction against the 80 % rule (100 = the rule is met)."""
    if frame is None or not frame.in_contact:
        return 0.0
    return float(min(100.0, 100.0 * frame.pleura_visible_fraction / VALID_VISIBLE_FRACTION))


def exam_text(progress: ExamProgress, now_ns: int) -> str:
    if progress.state == "waiting":
        return "exam: not started"
    done = sum(p.outcome != "running" for p in progress.points)
    lines = [f"exam {progress.state}: {done}/{progress.total_points} points"]
    current = progress.current
    if current is not None:
        elapsed = progress.point_elapsed_s(now_ns)
        lines.append(
            f"point {len(progress.points)} {current.name}: {elapsed:5.1f} s of "
            f"{progress.budget_s:.0f} s"
        )
    for p in progress.points:
        if p.outcome != "running":
            t = "-" if p.time_s is None else f"{p.time_s:.1f} s"
            lines.append(f"  {p.name}: {p.outcome} {t}")
    if progress.total_s is not None:
        lines.append(f"total {progress.total_s:.1f} s")
    return "\n".join(lines)
