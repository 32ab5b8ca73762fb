"""Reference vs constrained pose over time, read back from a recording.

The follower's state carries the operator's (safe) reference and the constrained pose the
controller tracked; its VF status says when a position or orientation constraint was active.
Both are matched by receive time.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import ormsgpack

from services.recorder.recovery import read_messages


@dataclass
class FixtureSeries:
    t_s: np.ndarray
    reference_position: np.ndarray
    constrained_position: np.ndarray
    reference_orientation: np.ndarray
    constrained_orientation: np.ndarray
    position_active: np.ndarray
    orientation_active: np.ndarray


def read_fixture_series(path: Path, session: str | None = None) -> FixtureSeries:
    states: list[tuple[int, dict]] = []
    vf: list[tuple[int, bool, bool]] = []
    for topic, record in read_messages(Path(path), session):
        if topic.endswith("/follower/state"):
            states.append((record.log_time, ormsgpack.unpackb(record.data)))
        elif topic.endswith("/follower/vf"):
            fields = ormsgpack.unpackb(record.data)
            vf.append(
                (
                    record.log_time,
                    bool(fields.get("position_active")),
                    bool(fields.get("orientation_active")),
                )
            )
    if not states:
        raise ValueError(f"{path} holds no follower/state messages")
    states.sort(key=lambda s: s[0])
    t = np.array([s[0] for s in states], dtype=np.int64)
    active_p = np.zeros(len(t), dtype=bool)
    active_o = np.zeros(len(t), dtype=bool)
    if vf:
        vf.sort(key=lambda v: v[0])
        vt = np.array([v[0] for v in vf], dtype=np.int64)
        idx = np.clip(np.searchsorted(vt, t), 0, len(vf) - 1)
        active_p = np.array([vf[i][1] for i in idx])
        active_o = np.array([vf[i][2] for i in idx])

    def column(name: str) -> np.ndarray:
        return np.array([s[1][name] for s in states], dtype=np.float64)

    return FixtureSeries(
        t_s=(t - t[0]) / 1e9,
        reference_position=column("reference_position"),
        constrained_position=column("constrained_position"),
        reference_orientation=column("reference_orientation"),
        constrained_orientation=column("constrained_orientation"),
        position_active=active_p,
        orientation_active=active_o,
    )
