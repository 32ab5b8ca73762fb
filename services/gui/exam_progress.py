"""Exam progress and the point timer, from the exam's events (as they arrive).

The GUI may join mid-exam: it then knows the current point from its first
`exam.point_started` and counts from the moment it saw it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from schemas import ExamEvent


@dataclass
class PointStatus:
    name: str
    outcome: str = "running"  # running, valid, failed, aborted
    time_s: float | None = None


@dataclass
class ExamProgress:
    budget_s: float = 120.0
    total_points: int = 0
    points: list[PointStatus] = field(default_factory=list)
    state: str = "waiting"  # waiting, running, finished, aborted
    total_s: float | None = None
    _point_started_ns: int | None = None
    _exam_started_ns: int | None = None

    def on_event(self, event: ExamEvent, now_ns: int) -> None:
        kind, values = event.kind, event.values
        if kind == "exam.started":
            self.__init__(budget_s=self.budget_s)  # type: ignore[misc]
            self.total_points = int(values.get("points", 0))
            self.state = "running"
            self._exam_started_ns = now_ns
        elif kind == "exam.point_started" and event.point:
            self.state = "running"
            self.points.append(PointStatus(event.point))
            self.total_points = max(self.total_points, int(values.get("index", 0)) + 1)
            self._point_started_ns = now_ns
            if self._exam_started_ns is None:
                self._exam_started_ns = now_ns
        elif kind == "exam.valid_acquisition":
            self._close("valid", values.get("time_to_valid_s"))
        elif kind == "exam.point_failed":
            self._close("failed", self.budget_s)
        elif kind == "exam.finished":
            self.state = "finished"
            self.total_s = values.get("total_s")
            self._point_started_ns = None
        elif kind == "exam.aborted":
            self._close("aborted", None)
            self.state = "aborted"
            self._point_started_ns = None

    def _close(self, outcome: str, time_s: float | None) -> None:
        if self.points and self.points[-1].outcome == "running":
            self.points[-1].outcome = outcome
            self.points[-1].time_s = time_s
        self._point_started_ns = None

    @property
    def current(self) -> PointStatus | None:
        if self.points and self.points[-1].outcome == "running":
            return self.points[-1]
        return None

    def point_elapsed_s(self, now_ns: int) -> float:
        if self._point_started_ns is None:
            return 0.0
        return (now_ns - self._point_started_ns) / 1e9

    def fraction_done(self) -> float:
        if not self.total_points:
            return 0.0
        done = sum(p.outcome != "running" for p in self.points)
        return min(1.0, done / self.total_points)
