"""Each exam point's contact force peaks, read back from a recording at the full 1 kHz.

The exam runner samples the force once per observation period, so its `max_force_n` is a
sampled peak, and a single-cycle spike at a rib may land on a sample or not. The recording
holds every follower state: here each point's span (from its exam.point_started event to
the next point's, or to the end of the exam) gets its impact peak (the largest |F| on any
axis in one cycle) and its quasi-static peak (the 50 ms mean, as the follower's force limit
is judged; services/exam/contact_force.py). A point seen in several exams of one
recording gets the newest exam's.

Times: on the lockstep clock the senders' stamps (`publish_time`), simulated time for every
site alike and exact; on wall clocks the recorder's receive time (`log_time`), the one clock
that orders the follower's and the leader's samples when the sites run on different hosts.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import ormsgpack

from services.exam.contact_force import impact_peak, quasi_static_peak
from services.recorder.recovery import read_messages

_ENDS = ("exam.finished", "exam.aborted", "exam.started")
"""Events that end the span of the point before them (a new exam ends the last one's)."""


@dataclass(frozen=True)
class PointForces:
    impact_n: float
    quasi_static_n: float


def read_point_forces(path: Path, session: str | None = None) -> dict[str, PointForces]:
    """Point name → its force peaks, for every point the recording saw started."""
    states: list[tuple[int, int]] = []  # (publish_time, log_time)
    forces: list[list[float]] = []
    starts: list[tuple[int, int, str]] = []  # (publish_time, log_time, point)
    ends: list[tuple[int, int]] = []
    lockstep = False
    for topic, record in read_messages(Path(path), session):
        if topic.endswith("/follower/state"):
            states.append((record.publish_time, record.log_time))
            forces.append(ormsgpack.unpackb(record.data)["wrench"][:3])
        elif topic.endswith("/exam/events"):
            event = ormsgpack.unpackb(record.data)
            lockstep = lockstep or event.get("sim_time_ns") is not None
            stamp = (record.publish_time, record.log_time)
            if event.get("kind") == "exam.point_started" and event.get("point"):
                starts.append((*stamp, str(event["point"])))
            elif event.get("kind") in _ENDS:
                ends.append(stamp)
    if not states:
        raise ValueError(f"{path} holds no follower/state messages")
    which = 0 if lockstep else 1
    t = np.asarray([s[which] for s in states], np.int64)
    order = np.argsort(t, kind="stable")
    t, f = t[order], np.asarray(forces, float)[order]
    begins = sorted((s[which], s[2]) for s in starts)
    bounds = np.sort(np.asarray([b for b, _ in begins] + [e[which] for e in ends], np.int64))
    out: dict[str, PointForces] = {}
    for start, name in begins:
        later = bounds[bounds > start]
        lo = np.searchsorted(t, start, side="left")
        hi = np.searchsorted(t, later[0], side="left") if later.size else len(t)
        if hi > lo:  # a point without a single state in its span has no peaks to report
            out[name] = PointForces(impact_peak(f[lo:hi]), quasi_static_peak(f[lo:hi]))
    return out
