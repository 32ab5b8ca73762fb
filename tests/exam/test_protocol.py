"""The exam protocol times points, fails them at the budget and scores misses with the penalty."""

from __future__ import annotations

import pytest

from schemas import ExamResult
from services.exam.protocol import ExamPlan, ExamProtocol

POINTS = ("right_ics2_mcl", "right_ics4_mcl", "left_ics2_mcl", "left_ics4_mcl")


def kinds(events):
    return [(e.kind, e.point) for e in events]


def test_a_valid_acquisition_ends_the_point_and_starts_the_next_at_that_time() -> None:
    protocol = ExamProtocol(ExamPlan(POINTS))
    events = protocol.start(100.0)
    assert kinds(events) == [("exam.started", None), ("exam.point_started", POINTS[0])]
    assert protocol.tick(150.0) == []
    events = protocol.valid_acquisition(130.5)
    assert kinds(events) == [
        ("exam.valid_acquisition", POINTS[0]),
        ("exam.point_started", POINTS[1]),
    ]
    assert events[0].values["time_to_valid_s"] == pytest.approx(30.5)
    assert protocol.current.name == POINTS[1]
    assert protocol.current.started_s == pytest.approx(30.5)


def test_a_point_fails_when_its_budget_runs_out_and_scores_budget_plus_penalty() -> None:
    protocol = ExamProtocol(ExamPlan(POINTS[:2], budget_s=120.0, miss_penalty_s=120.0))
    protocol.start(0.0)
    assert protocol.tick(119.99) == []
    events = protocol.tick(120.3)
    assert kinds(events) == [("exam.point_failed", POINTS[0]), ("exam.point_started", POINTS[1])]
    # The next budget starts at the deadline, not at the (late) tick.
    assert protocol.current.started_s == pytest.approx(120.0)
    events = protocol.valid_acquisition(150.0)
    assert kinds(events)[-1] == ("exam.finished", None)
    result = protocol.result("e1")
    first, second = result.points
    assert first.failed and first.time_to_valid_s is None and first.scored_s == 240.0
    assert not second.failed and second.time_to_valid_s == pytest.approx(30.0)
    assert result.total_s == pytest.approx(270.0)
    assert result.failures == 1
    assert protocol.finished and protocol.current is None
    assert protocol.valid_acquisition(151.0) == []  # nothing after the end


def test_an_acquisition_after_the_budget_is_a_miss() -> None:
    protocol = ExamProtocol(ExamPlan(POINTS[:1], budget_s=10.0))
    protocol.start(0.0)
    events = protocol.valid_acquisition(12.0)
    assert kinds(events) == [("exam.point_failed", POINTS[0]), ("exam.finished", None)]


def test_observations_tally_contact_shadow_force_activations_and_rib_contacts() -> None:
    protocol = ExamProtocol(ExamPlan(POINTS[:2]))
    protocol.start(0.0)
    for i in range(100):
        protocol.observe(
            0.01,
            in_contact=i >= 50,
            max_force_n=0.1 * i,
            vf_active=(i // 10) % 2 == 1,  # five rising edges
            shadowed=60 <= i < 70,
            over_rib=60 <= i < 70 or 80 <= i < 85,
        )
    tally = protocol.current
    assert tally.time_in_contact_s == pytest.approx(0.5)
    assert tally.time_in_shadow_s == pytest.approx(0.1)
    assert tally.max_force_n == pytest.approx(9.9)
    assert tally.vf_activations == 5
    assert tally.rib_contacts == 2
    protocol.valid_acquisition(5.0)
    assert protocol.current.vf_activations == 0  # the next point starts its own tally


def test_abort_counts_the_rest_as_misses_and_the_result_validates() -> None:
    protocol = ExamProtocol(ExamPlan(POINTS))
    protocol.start(0.0)
    protocol.valid_acquisition(20.0)
    events = protocol.abort(50.0, "operator stopped")
    assert kinds(events) == [("exam.aborted", POINTS[1])]
    fields = protocol.result("e2", vf_enabled=True, operator="expert", seed=3).as_fields()
    result = ExamResult(epoch=1, seq=1, send_time_ns=1, **fields)
    assert [p.failed for p in result.points] == [False, True, True, True]
    assert result.aborted and result.failures == 3
    assert result.total_s == pytest.approx(20.0 + 3 * 240.0)


@pytest.mark.parametrize(
    "plan",
    [dict(points=()), dict(points=("a", "a")), dict(points=("a",), budget_s=0.0)],
)
def test_a_bad_plan_is_refused_with_its_reason(plan) -> None:
    with pytest.raises(ValueError):
        ExamPlan(**plan)
