"""Force peaks per exam point: the pure peaks, and read back from an MCAP written with the
recorder's own sink (real FollowerState and ExamEvent payloads), then filled into rows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from schemas import ExamEvent, encode, encoding_for
from schemas.examples import examples
from services.exam.contact_force import impact_peak, quasi_static_peak
from services.recorder.mcap_sink import McapSink
from services.recorder.point_forces import read_point_forces
from services.study.recorded_forces import fill_recorded_forces

MS = 1_000_000
SESSION = "forces"


def test_a_one_cycle_spike_is_an_impact_not_a_quasi_static_force():
    f = np.zeros((500, 3))
    f[:, 2] = 4.0
    f[200, 2] = 60.0
    assert impact_peak(f) == 60.0
    assert quasi_static_peak(f) == pytest.approx(4.0 + 56.0 / 50)
    f[300:360, 0] = -9.0  # held 60 ms: quasi-static, whatever its sign
    assert quasi_static_peak(f) == pytest.approx(9.0)
    assert quasi_static_peak(np.full((10, 3), 2.0)) == pytest.approx(2.0)  # shorter than 50
    assert impact_peak(np.empty((0, 3))) == 0.0 == quasi_static_peak(np.empty((0, 3)))


def _put(sink: McapSink, key: str, message, t_ns: int) -> None:
    sink.write(key, encoding_for(type(message)), encode(message), t_ns + 50_000, t_ns)


def _event(seq: int, kind: str, t_ns: int, point: str | None = None) -> ExamEvent:
    return ExamEvent(epoch=3, seq=seq, send_time_ns=t_ns, site="leader", kind=kind, point=point)


STATE_KEY = f"pleura/{SESSION}/follower/state"
EVENTS_KEY = f"pleura/{SESSION}/exam/events"


def _record(path: Path, fz, events: dict[int, list[tuple[int, ExamEvent]]], n: int) -> None:
    """`n` follower states at 1 kHz with force z `fz(i)`; before state i, `events[i]`
    (each at its own time)."""
    sink = McapSink(path, chunk_size=20_000)
    template = examples()["pleura.FollowerState"]
    for i in range(n):
        t = i * MS
        for at, event in events.get(i, []):
            _put(sink, EVENTS_KEY, event, at)
        wrench = (0.0, 0.0, fz(i), 0.0, 0.0, 0.0)
        state = template.model_copy(update={"seq": i + 1, "send_time_ns": t, "wrench": wrench})
        _put(sink, STATE_KEY, state, t)
    sink.finish()


def _recording(path: Path) -> None:
    """Point A (0–1 s): 5 N held, one 40 N cycle. Point B (1–2 s): 8 N held 100 ms, no
    spike. After the exam (2–2.5 s): 90 N, which belongs to no point."""

    def fz(i: int) -> float:
        held = 5.0 if i < 1000 else (8.0 if 1400 <= i < 1500 else 1.0)
        return -(40.0 if i == 500 else (90.0 if i >= 2000 else held))

    events = {
        0: [(0, _event(1, "exam.point_started", 0, "A"))],
        1000: [(1000 * MS, _event(2, "exam.point_started", 1000 * MS, "B"))],
        2000: [(2000 * MS, _event(3, "exam.finished", 2000 * MS))],
    }
    _record(path, fz, events, 2500)


def test_each_point_gets_the_peaks_of_its_own_span(tmp_path: Path):
    mcap = tmp_path / "trials" / "t1" / "trial.mcap"
    mcap.parent.mkdir(parents=True)
    _recording(mcap)
    forces = read_point_forces(mcap)
    assert set(forces) == {"A", "B"}
    assert forces["A"].impact_n == pytest.approx(40.0)
    assert forces["A"].quasi_static_n == pytest.approx(5.0 + 35.0 / 50)
    assert forces["B"].impact_n == pytest.approx(8.0)
    assert forces["B"].quasi_static_n == pytest.approx(8.0)
    rows = [
        {"trial_id": "t1", "point": "A", "quasi_static_force_n": None, "impact_force_n": None},
        {"trial_id": "t1", "point": "C", "quasi_static_force_n": None, "impact_force_n": None},
        {"trial_id": "t2", "point": "A", "quasi_static_force_n": None, "impact_force_n": None},
    ]
    assert fill_recorded_forces(rows, tmp_path, {"t1": "trials/t1"}) == 1
    assert rows[0]["impact_force_n"] == pytest.approx(40.0)
    assert rows[1]["impact_force_n"] is None and rows[2]["impact_force_n"] is None


def test_a_recording_without_follower_state_says_so(tmp_path: Path):
    sink = McapSink(tmp_path / "empty.mcap")
    _put(sink, f"pleura/{SESSION}/exam/events", _event(1, "exam.started", 0), 0)
    sink.finish()
    with pytest.raises(ValueError, match="no follower/state"):
        read_point_forces(tmp_path / "empty.mcap")


def test_a_restarted_exam_ends_the_last_point_of_the_one_before(tmp_path: Path):
    """Exam 1 never finished (its leader was restarted); exam 2 examines the same point."""
    restart, again = 1000 * MS, 1000 * MS + MS // 2
    events = {
        0: [(0, _event(1, "exam.point_started", 0, "A"))],
        1000: [
            (restart, _event(2, "exam.started", restart)),
            (again, _event(3, "exam.point_started", again, "A")),
        ],
    }
    _record(tmp_path / "two.mcap", lambda i: 10.0 if i < 1000 else 3.0, events, 2000)
    forces = read_point_forces(tmp_path / "two.mcap")
    assert forces["A"].impact_n == pytest.approx(3.0)  # the newest exam's, to the recording's end
    assert forces["A"].quasi_static_n == pytest.approx(3.0)
