"""The exam protocol on a site: tells the operator where to go, scores, publishes the record.

It runs inside the leader's 1 kHz cycle but does its work every `period_s` (10 ms) only:
observations are cheap tallies, events are rare. Valid acquisitions come from the ultrasound
site (`us.valid_acquisition` events, the 2 s rule judged on the ground truth); one counts for
the current point only if the probe is then within `accept_radius_m` of that point's scoring
position (the examiner's check that the right intercostal space was imaged).
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Mapping, Sequence
from typing import Protocol

import numpy as np

from schemas import ExamEvent, ExamResult, FollowerState, UltrasoundFrame, VFStatus
from services.exam.protocol import ExamPlan, ExamProtocol, ProtocolEvent
from services.site.qos import StreamKind
from services.site.site import Received, Site

log = logging.getLogger("pleura.exam")

VALIDITY_FRACTION = 0.8


class ExamOperator(Protocol):
    """What the runner asks of whoever holds the probe (the virtual operator, a person's
    GUI prompt): go to a point, leave at the end."""

    def start_point(self, name: str) -> None: ...

    def retract(self) -> None: ...


class ExamRunner:
    def __init__(
        self,
        site: Site,
        operator: ExamOperator | None,
        plan: ExamPlan,
        *,
        vf_enabled: bool,
        exam_id: str,
        scoring_points: Mapping[str, Sequence[float]] | None = None,
        accept_radius_m: float = 0.02,
        operator_name: str = "",
        seed: int | None = None,
        period_s: float = 0.01,
    ) -> None:
        missing = set(plan.points) - set(scoring_points or plan.points)
        if missing:
            raise ValueError(f"no scoring position for exam points {sorted(missing)}")
        self.site = site
        self.operator = operator
        self.protocol = ExamProtocol(plan)
        self.vf_enabled = vf_enabled
        self.exam_id = exam_id
        self.scoring = {k: np.asarray(v, float) for k, v in (scoring_points or {}).items()}
        self.accept_radius_m = accept_radius_m
        self.operator_name = operator_name
        self.seed = seed
        self.period_ns = round(period_s * 1e9)
        self.result: ExamResult | None = None
        self.rejected_acquisitions = 0
        self._acquisitions: deque[int] = deque(maxlen=64)
        self._frame: UltrasoundFrame | None = None
        self._next_ns: int | None = None
        self._last_ns: int | None = None
        self._result_pub = site.publisher(site.keys.exam_result, ExamResult, StreamKind.EVENT)
        self._events = site.publisher(site.keys.exam_events, ExamEvent, StreamKind.EVENT)
        site.subscribe(site.keys.exam_events, ExamEvent, self._on_event)

    # -- delivery thread: only record, never act ---------------------------------------
    def _on_event(self, received: Received[ExamEvent]) -> None:
        if received.message.kind == "us.valid_acquisition":
            self._acquisitions.append(self.site.clock.now_ns())

    def observe_ultrasound(self, frame: UltrasoundFrame) -> None:
        self._frame = frame

    # -- the site's loop ---------------------------------------------------------------
    @property
    def finished(self) -> bool:
        return self.protocol.finished

    def start(self, t_ns: int) -> None:
        self._publish(self.protocol.start(t_ns / 1e9))
        self._next_ns = self._last_ns = t_ns

    def cycle(self, t_ns: int, state: FollowerState | None, vf: VFStatus | None) -> None:
        """Call every cycle; does its work once per period."""
        if self._next_ns is None or self.protocol.finished or t_ns < self._next_ns:
            return
        self._next_ns = t_ns + self.period_ns
        dt = (t_ns - self._last_ns) / 1e9 if self._last_ns is not None else 0.0
        self._last_ns = t_ns
        events: list[ProtocolEvent] = []
        if state is not None:
            frame = self._frame
            in_contact = bool(frame.in_contact) if frame is not None else False
            shadowed = in_contact and frame.pleura_visible_fraction < VALIDITY_FRACTION
            over_rib = in_contact and frame.pleura_visible_fraction < 0.5
            force = max(abs(f) for f in state.wrench[:3])
            vf_active = vf is not None and (vf.position_active or vf.orientation_active)
            self.protocol.observe(
                dt,
                in_contact=in_contact,
                max_force_n=force if in_contact else 0.0,
                vf_active=vf_active,
                shadowed=shadowed,
                over_rib=over_rib,
            )
            while self._acquisitions:
                at_ns = self._acquisitions.popleft()
                if self._at_current_point(state):
                    events += self.protocol.valid_acquisition(at_ns / 1e9)
                else:
                    self.rejected_acquisitions += 1
        events += self.protocol.tick(t_ns / 1e9)
        self._publish(events)

    def _at_current_point(self, state: FollowerState) -> bool:
        current = self.protocol.current
        if current is None:
            return False
        target = self.scoring.get(current.name)
        if target is None:
            return True
        return float(np.linalg.norm(np.asarray(state.tcp_position) - target)) <= (
            self.accept_radius_m
        )

    def abort(self, t_ns: int, reason: str) -> None:
        self._publish(self.protocol.abort(t_ns / 1e9, reason))

    def _publish(self, events: list[ProtocolEvent]) -> None:
        for event in events:
            self._events.publish(
                site=self.site.name, kind=event.kind, detail=event.detail, point=event.point,
                values=dict(event.values), sim_time_ns=self.site.sim_time_ns(),
            )  # fmt: skip
            log.info("%s %s at %.1f s", event.kind, event.point or "", event.t_s)
            if event.kind == "exam.point_started" and self.operator is not None:
                self.operator.start_point(event.point)
        if self.protocol.finished and self.result is None:
            if self.operator is not None:
                self.operator.retract()
            fields = self.protocol.result(
                self.exam_id,
                vf_enabled=self.vf_enabled,
                operator=self.operator_name,
                seed=self.seed,
            ).as_fields()
            self.result = self._result_pub.publish(**fields)
