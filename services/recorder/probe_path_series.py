"""The probe's path, its contact and the anatomy model, read back from a recording."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import ormsgpack

from schemas import AnatomyModel, decode
from services.recorder.recovery import read_messages


@dataclass
class ProbePathSeries:
    t_s: np.ndarray
    tcp_position: np.ndarray
    in_contact: np.ndarray
    vf_active: np.ndarray
    """A rib (position) fixture was active."""
    rib_centre_lines: list[np.ndarray] = field(default_factory=list)
    exam_points: dict[str, np.ndarray] = field(default_factory=dict)


def _at(times: np.ndarray, event_t: list[int], values: list[bool]) -> np.ndarray:
    """The last event value at or before each time (False before the first event)."""
    if not event_t:
        return np.zeros(len(times), dtype=bool)
    order = np.argsort(event_t)
    et = np.asarray(event_t, np.int64)[order]
    ev = np.asarray(values, bool)[order]
    idx = np.searchsorted(et, times, side="right") - 1
    return np.where(idx >= 0, ev[np.clip(idx, 0, None)], False)


def read_probe_path(path: Path, session: str | None = None, every: int = 10) -> ProbePathSeries:
    """Every `every`-th follower state (1 kHz is more than a figure needs)."""
    t, positions = [], []
    contact_t, contact = [], []
    vf_t, vf = [], []
    model: AnatomyModel | None = None
    n_state = 0
    for topic, record in read_messages(Path(path), session):
        if topic.endswith("/follower/state"):
            n_state += 1
            if n_state % every == 0:
                t.append(record.log_time)
                positions.append(ormsgpack.unpackb(record.data)["tcp_position"])
        elif topic.endswith("/follower/us"):
            contact_t.append(record.log_time)
            contact.append(bool(ormsgpack.unpackb(record.data).get("in_contact")))
        elif topic.endswith("/follower/vf"):
            fields = ormsgpack.unpackb(record.data)
            vf_t.append(record.log_time)
            vf.append(bool(fields.get("position_active")))  # the rib fixtures, not the cones
        elif topic.endswith("/anatomy/model"):
            model = decode(record.data, AnatomyModel)  # type: ignore[assignment]
    if not t:
        raise ValueError(f"{path} holds no follower/state messages")
    times = np.asarray(t, np.int64)
    series = ProbePathSeries(
        t_s=(times - times[0]) / 1e9,
        tcp_position=np.asarray(positions, float),
        in_contact=_at(times, contact_t, contact),
        vf_active=_at(times, vf_t, vf),
    )
    if model is not None:
        series.rib_centre_lines = [np.asarray(tube.centre_line) for tube in model.tubes]
        series.exam_points = {p.name: np.asarray(p.position) for p in model.exam_points}
    return series
