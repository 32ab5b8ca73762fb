"""Each exam point's contact force peaks, read back from a recording at the full 1 kHz.

The exam runner samples the force once per observation period, so its `max_force_n` is a
sampled peak, and a single-cycle spike at a rib may land on a sample or not. The recording
holds every follower state: here each point's span (from its exam.point_started event to
the next point's, or to the end of the exam) gets its impact peak (the largest |F| on any
axis in one cycle) and its quasi-static peak (the 50 ms mean, as the follower's force limit
is judged; services/follower/contact_force.py). Times are the senders' stamps, which on the
lockstep clock are simulated time for every site alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import ormsgpack
from mcap.records import Channel, Message

from services.follower.contact_force import impact_peak, quasi_static_peak
from services.recorder.recovery import read_records

_ENDS = ("exam.finished", "exam.aborted")


@dataclass(frozen=True)
class PointForces:
    impact_n: float
    quasi_static_n: float


def read_point_forces(path: Path, session: str | None = None) -> dict[str, PointForces]:
    """Point name → its force peaks, for every point the recording saw started."""
    topics: dict[int, str] = {}
    times: list[int] = []
    forces: list[list[float]] = []
    starts: list[tuple[int, str]] = []
    end_ns: int | None = None
    for record in read_records(Path(path)):
        if isinstance(record, Channel):
            topics[record.id] = record.topic
            continue
        if not isinstance(record, Message):
            continue
        topic = topics.get(record.channel_id, "")
        if session is not None and not topic.startswith(f"pleura/{session}/"):
            continue
        if topic.endswith("/follower/state"):
            times.append(record.publish_time)
            forces.append(ormsgpack.unpackb(record.data)["wrench"][:3])
        elif topic.endswith("/exam/events"):
            event = ormsgpack.unpackb(record.data)
            if event.get("kind") == "exam.point_started" and event.get("point"):
                starts.append((int(event["send_time_ns"]), str(event["point"])))
            elif event.get("kind") in _ENDS:
                end_ns = int(event["send_time_ns"])
    if not times:
        raise ValueError(f"{path} holds no follower/state messages")
    t = np.asarray(times, np.int64)
    order = np.argsort(t, kind="stable")
    t, f = t[order], np.asarray(forces, float)[order]
    starts.sort()
    out: dict[str, PointForces] = {}
    for i, (start, name) in enumerate(starts):
        stop = starts[i + 1][0] if i + 1 < len(starts) else end_ns
        lo = np.searchsorted(t, start, side="left")
        hi = len(t) if stop is None else np.searchsorted(t, stop, side="left")
        span = f[lo:hi]
        out[name] = PointForces(impact_peak(span), quasi_static_peak(span))
    return out
