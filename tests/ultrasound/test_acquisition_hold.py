"""The paper's "valid, held 2 s" rule over time, on frame verdicts at 25 Hz."""

from __future__ import annotations

from services.ultrasound.acquisition_hold import (
    FRAME_INVALID,
    FRAME_VALID,
    VALID_ACQUISITION,
    AcquisitionHold,
)

PERIOD_NS = 40_000_000  # 25 Hz


def _feed(hold: AcquisitionHold, verdicts: list[bool], start_ns: int = 0) -> list:
    events = []
    for k, valid in enumerate(verdicts):
        events += hold.update(start_ns + k * PERIOD_NS, valid)
    return events


def test_valid_for_1_9_s_is_not_yet_an_acquisition_2_0_s_is() -> None:
    hold = AcquisitionHold()
    # Frames at 0, 40 ms, ..., 1.88 s: the run has lasted 1.88 s (< 2 s).
    events = _feed(hold, [True] * 48)
    assert [e.kind for e in events] == [FRAME_VALID]
    assert hold.held_s(47 * PERIOD_NS) == 1.88
    # 1.92 s, 1.96 s: still not; 2.00 s: the acquisition, exactly once.
    assert hold.update(48 * PERIOD_NS, True) == []
    assert hold.update(49 * PERIOD_NS, True) == []
    done = hold.update(50 * PERIOD_NS, True)
    assert [e.kind for e in done] == [VALID_ACQUISITION]
    assert done[0].held_s == 2.0
    assert _feed(hold, [True] * 50, 51 * PERIOD_NS) == []  # not repeated while held
    assert hold.acquisitions == 1


def test_an_invalid_frame_resets_the_hold() -> None:
    hold = AcquisitionHold()
    events = _feed(hold, [True] * 45 + [False] + [True] * 51)
    kinds = [e.kind for e in events]
    # valid run, broken at 1.8 s, a new run from 1.84 s reaching 2 s at 3.84 s.
    assert kinds == [FRAME_VALID, FRAME_INVALID, FRAME_VALID, VALID_ACQUISITION]
    assert events[1].t_ns == 45 * PERIOD_NS and events[1].held_s == 1.76
    assert events[3].t_ns == (46 + 50) * PERIOD_NS
    assert events[3].held_s == 2.0


def test_a_gap_in_the_frames_breaks_the_hold() -> None:
    hold = AcquisitionHold()
    _feed(hold, [True] * 30)  # 0 .. 1.16 s
    # Frames stop for 0.5 s (> 0.25 s), then resume valid: a new run starts.
    resume = 29 * PERIOD_NS + 500_000_000
    kinds = [e.kind for e in hold.update(resume, True)]
    assert kinds == [FRAME_INVALID, FRAME_VALID]
    assert _feed(hold, [True] * 49, resume + PERIOD_NS) == []  # up to 1.96 s after resuming
    assert hold.held_s(resume + 49 * PERIOD_NS) == 1.96
    assert [e.kind for e in hold.update(resume + 50 * PERIOD_NS, True)] == [VALID_ACQUISITION]


def test_the_first_frame_states_where_it_starts_then_only_transitions() -> None:
    hold = AcquisitionHold()
    assert [e.kind for e in hold.update(0, False)] == [FRAME_INVALID]
    assert _feed(hold, [False] * 10, PERIOD_NS) == []
    assert [e.kind for e in hold.update(11 * PERIOD_NS, True)] == [FRAME_VALID]
    assert [e.kind for e in hold.update(12 * PERIOD_NS, False)] == [FRAME_INVALID]
