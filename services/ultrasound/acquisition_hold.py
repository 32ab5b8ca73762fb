"""The paper's "held 2 s" rule over a stream of frame verdicts, with the events it implies.

Fed one (time, valid) per frame, in order. It reports the transitions: `frame_valid` when a
run of valid frames starts (or on the first frame, whichever it is), `frame_invalid` when it
ends, and `valid_acquisition` once per run, on the first frame at which the run has lasted
`hold_s` (measured from its first valid frame, in the frame clock: wall or simulated). A gap in
the frames longer than `max_frame_gap_s` ends a run as an invalid frame would.
"""

from __future__ import annotations

from dataclasses import dataclass

from services.ultrasound.validity import ValidityRule

FRAME_VALID = "frame_valid"
FRAME_INVALID = "frame_invalid"
VALID_ACQUISITION = "valid_acquisition"


@dataclass(frozen=True)
class HoldEvent:
    kind: str
    """One of FRAME_VALID, FRAME_INVALID, VALID_ACQUISITION."""
    t_ns: int
    held_s: float


class AcquisitionHold:
    def __init__(self, rule: ValidityRule | None = None) -> None:
        rule = rule or ValidityRule()
        self.hold_ns = round(rule.hold_s * 1e9)
        self.max_gap_ns = round(rule.max_frame_gap_s * 1e9)
        self.valid: bool | None = None
        self.since_ns: int | None = None
        self.last_ns: int | None = None
        self.acquired = False
        self.acquisitions = 0

    def held_s(self, t_ns: int) -> float:
        """How long the current run of valid frames has lasted at `t_ns` (0 if none)."""
        if not self.valid or self.since_ns is None:
            return 0.0
        return (t_ns - self.since_ns) / 1e9

    def update(self, t_ns: int, valid: bool) -> list[HoldEvent]:
        events: list[HoldEvent] = []
        gap = self.last_ns is not None and t_ns - self.last_ns > self.max_gap_ns
        if self.valid and (gap or not valid):
            events.append(HoldEvent(FRAME_INVALID, t_ns, self.held_s(self.last_ns or t_ns)))
            self.valid, self.since_ns, self.acquired = False, None, False
        if valid and not self.valid:
            self.valid, self.since_ns, self.acquired = True, t_ns, False
            events.append(HoldEvent(FRAME_VALID, t_ns, 0.0))
        elif not valid and self.valid is None:
            self.valid = False
            events.append(HoldEvent(FRAME_INVALID, t_ns, 0.0))
        if self.valid and not self.acquired and t_ns - self.since_ns >= self.hold_ns:
            self.acquired = True
            self.acquisitions += 1
            events.append(HoldEvent(VALID_ACQUISITION, t_ns, self.held_s(t_ns)))
        self.last_ns = t_ns
        return events
