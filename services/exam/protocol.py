"""The exam protocol of the paper, as a pure state machine: points in order, a budget each.

Each point's budget starts when the previous point ends (moving the probe there is part of
the task). A point is done at its first valid acquisition (the ultrasound site's 2 s rule);
a point still without one when its budget runs out is a miss, scored as the budget plus the
miss penalty. The protocol takes times and observations and returns the events to publish;
it knows nothing about Zenoh, devices or the robot.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from schemas.exam_result import PointResult

EXAM_BUDGET_S = 120.0
MISS_PENALTY_S = 120.0


@dataclass(frozen=True)
class ExamPlan:
    points: tuple[str, ...]
    budget_s: float = EXAM_BUDGET_S
    miss_penalty_s: float = MISS_PENALTY_S

    def __post_init__(self) -> None:
        if not self.points:
            raise ValueError("an exam needs at least one point")
        if len(set(self.points)) != len(self.points):
            raise ValueError(f"exam points repeat: {list(self.points)}")
        if not self.budget_s > 0:
            raise ValueError(f"budget_s must be > 0, got {self.budget_s}")
        if not self.miss_penalty_s >= 0:
            raise ValueError(f"miss_penalty_s must be >= 0, got {self.miss_penalty_s}")


@dataclass(frozen=True)
class ProtocolEvent:
    """An ExamEvent to publish: kind `exam.*`, the point it concerns, figures."""

    kind: str
    point: str | None
    t_s: float
    values: dict[str, float] = field(default_factory=dict)
    detail: str = ""


@dataclass
class PointTally:
    """What happened while one point was being examined."""

    name: str
    started_s: float
    time_in_contact_s: float = 0.0
    time_in_shadow_s: float = 0.0
    vf_activations: int = 0
    max_force_n: float = 0.0
    rib_contacts: int = 0
    valid_at_s: float | None = None
    failed: bool = False
    ended_s: float | None = None

    def result(self, plan: ExamPlan) -> PointResult:
        time_to_valid = None if self.valid_at_s is None else self.valid_at_s - self.started_s
        scored = plan.budget_s + plan.miss_penalty_s if time_to_valid is None else time_to_valid
        return PointResult(
            name=self.name,
            started_s=self.started_s,
            time_to_valid_s=time_to_valid,
            failed=self.failed,
            scored_s=scored,
            time_in_contact_s=self.time_in_contact_s,
            time_in_shadow_s=self.time_in_shadow_s,
            vf_activations=self.vf_activations,
            max_force_n=self.max_force_n,
            rib_contacts=self.rib_contacts,
        )


class ExamProtocol:
    """Points in order; `start`, then `tick`/`observe`/`valid_acquisition` as time goes on."""

    def __init__(self, plan: ExamPlan) -> None:
        self.plan = plan
        self.tallies: list[PointTally] = []
        self.started_at_s: float | None = None
        self.finished_at_s: float | None = None
        self.aborted = False
        self._vf_was_active = False
        self._rib_was_touched = False

    @property
    def current(self) -> PointTally | None:
        if self.finished or not self.tallies:
            return None
        return self.tallies[-1]

    @property
    def finished(self) -> bool:
        return self.finished_at_s is not None

    def start(self, t_s: float) -> list[ProtocolEvent]:
        if self.started_at_s is not None:
            raise RuntimeError("the exam has already started")
        self.started_at_s = t_s
        return [
            ProtocolEvent("exam.started", None, 0.0, {"points": float(len(self.plan.points))}),
            *self._begin(0, 0.0),
        ]

    def _elapsed(self, t_s: float) -> float:
        if self.started_at_s is None:
            raise RuntimeError("the exam has not started")
        return t_s - self.started_at_s

    def _begin(self, index: int, at_s: float) -> list[ProtocolEvent]:
        name = self.plan.points[index]
        self.tallies.append(PointTally(name, at_s))
        self._vf_was_active = False
        self._rib_was_touched = False
        return [ProtocolEvent("exam.point_started", name, at_s, {"index": float(index)})]

    def _end_point(self, at_s: float) -> list[ProtocolEvent]:
        tally = self.tallies[-1]
        tally.ended_s = at_s
        index = len(self.tallies)
        if index < len(self.plan.points):
            return self._begin(index, at_s)
        self.finished_at_s = at_s
        result = self.result("")
        return [
            ProtocolEvent(
                "exam.finished",
                None,
                at_s,
                {"total_s": result.total_s, "failures": float(result.failures)},
            )
        ]

    def valid_acquisition(self, t_s: float) -> list[ProtocolEvent]:
        """The ultrasound site reports the 2 s rule met (at the current point's location)."""
        tally = self.current
        if tally is None:
            return []
        at = self._elapsed(t_s)
        if at - tally.started_s > self.plan.budget_s:
            return self.tick(t_s)  # too late: the budget ran out first
        tally.valid_at_s = at
        event = ProtocolEvent(
            "exam.valid_acquisition", tally.name, at, {"time_to_valid_s": at - tally.started_s}
        )
        return [event, *self._end_point(at)]

    def tick(self, t_s: float) -> list[ProtocolEvent]:
        """Fail the current point once its budget has run out."""
        tally = self.current
        if tally is None:
            return []
        at = self._elapsed(t_s)
        deadline = tally.started_s + self.plan.budget_s
        if at < deadline:
            return []
        tally.failed = True
        event = ProtocolEvent(
            "exam.point_failed", tally.name, deadline, {"penalty_s": self.plan.miss_penalty_s}
        )
        return [event, *self._end_point(deadline)]

    def observe(
        self,
        dt_s: float,
        *,
        in_contact: bool,
        max_force_n: float,
        vf_active: bool,
        shadowed: bool = False,
        over_rib: bool = False,
    ) -> None:
        """Accumulate one observation period of the current point (no events)."""
        tally = self.current
        if tally is None:
            return
        if in_contact:
            tally.time_in_contact_s += dt_s
            if shadowed:
                tally.time_in_shadow_s += dt_s
        tally.max_force_n = max(tally.max_force_n, max_force_n)
        if vf_active and not self._vf_was_active:
            tally.vf_activations += 1
        self._vf_was_active = vf_active
        touching_rib = in_contact and over_rib
        if touching_rib and not self._rib_was_touched:
            tally.rib_contacts += 1
        self._rib_was_touched = touching_rib

    def abort(self, t_s: float, reason: str) -> list[ProtocolEvent]:
        """End early (stop, fault): the current point and those not reached are misses."""
        if self.finished or self.started_at_s is None:
            return []
        at = self._elapsed(t_s)
        self.aborted = True
        current = self.tallies[-1]
        current.failed = current.valid_at_s is None
        current.ended_s = at
        self.finished_at_s = at
        return [ProtocolEvent("exam.aborted", current.name, at, detail=reason)]

    def result(self, exam_id: str, **fields) -> ExamResultFields:
        points = [t.result(self.plan) for t in self.tallies]
        for name in self.plan.points[len(points) :]:
            points.append(
                PointTally(name, self.finished_at_s or 0.0, failed=True).result(self.plan)
            )
        return ExamResultFields(
            exam_id=exam_id,
            budget_s=self.plan.budget_s,
            miss_penalty_s=self.plan.miss_penalty_s,
            points=points,
            total_s=sum(p.scored_s for p in points),
            failures=sum(p.failed for p in points),
            aborted=self.aborted,
            extra=fields,
        )


@dataclass(frozen=True)
class ExamResultFields:
    """The ExamResult's fields (a site publishes them with its header)."""

    exam_id: str
    budget_s: float
    miss_penalty_s: float
    points: list[PointResult]
    total_s: float
    failures: int
    aborted: bool
    extra: dict

    def as_fields(self) -> dict:
        return {
            "exam_id": self.exam_id,
            "budget_s": self.budget_s,
            "miss_penalty_s": self.miss_penalty_s,
            "points": self.points,
            "total_s": self.total_s,
            "failures": self.failures,
            "aborted": self.aborted,
            **self.extra,
        }
