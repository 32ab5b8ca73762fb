"""A recorded leader stream played back as a device: re-run an operator against another setting.

Samples are played by their own timestamps (the lockstep clock's sim time when the recording
has it, else the sender's send time), sample-and-hold, from the first `read` after `align`.
By default the stream is re-aligned on the robot: its motion relative to its first pose is
applied from the robot's TCP at `align` (positions as offsets, orientations as base-frame
rotations), so a recording made from another start pose does not make the robot jump.
`absolute=True` plays the recorded poses as they are (the follower's approach limiter then
takes the robot there). After the last sample the last pose is held, engaged as recorded;
`loop=True` starts over.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from services.geometry import so3
from services.leader.device import DeviceReading, Quat, Vec3


@dataclass(frozen=True)
class RecordedCommand:
    t_ns: int
    """On the recording's own clock; only differences matter."""
    position: Vec3
    orientation: Quat
    engaged: bool
    buttons: int = 0


class ReplayDevice:
    def __init__(
        self,
        commands: Sequence[RecordedCommand],
        absolute: bool = False,
        rate: float = 1.0,
        loop: bool = False,
        name: str = "replay",
    ) -> None:
        if not commands:
            raise ValueError("nothing to replay: the stream is empty")
        if not rate > 0.0:
            raise ValueError("the replay rate must be positive")
        self.commands = sorted(commands, key=lambda c: c.t_ns)
        self._times = np.array([c.t_ns for c in self.commands], dtype=np.int64)
        self.absolute = absolute
        self.rate = rate
        self.loop = loop
        self.name = name
        self._aligned = False
        self._start_ns: int | None = None
        self._index = 0
        self._anchor: tuple[np.ndarray, Quat, RecordedCommand] | None = None

    @property
    def duration_s(self) -> float:
        return float(self._times[-1] - self._times[0]) / 1e9

    @property
    def finished(self) -> bool:
        return (
            not self.loop and self._index == len(self.commands) - 1 and self._start_ns is not None
        )

    @property
    def index(self) -> int:
        """The sample played last."""
        return self._index

    def _sample_at(self, t_ns: int) -> RecordedCommand:
        if self._start_ns is None:
            self._start_ns = t_ns
        elapsed = int((t_ns - self._start_ns) * self.rate)
        span = int(self._times[-1] - self._times[0])
        if self.loop and span > 0:
            elapsed %= span + 1
        target = self._times[0] + elapsed
        self._index = max(0, int(np.searchsorted(self._times, target, side="right")) - 1)
        return self.commands[self._index]

    def read(self, t_ns: int) -> DeviceReading:
        if not self._aligned:
            first = self.commands[0]
            return DeviceReading(first.position, first.orientation, engaged=False)
        c = self._sample_at(t_ns)
        if self.absolute or self._anchor is None:
            return DeviceReading(c.position, c.orientation, c.engaged, c.buttons)
        tcp_p, tcp_q, ref = self._anchor
        position = tcp_p + (np.asarray(c.position) - np.asarray(ref.position))
        turn = so3.compose(
            so3.unit(c.orientation), so3.inverse(so3.unit(ref.orientation))
        )
        orientation = so3.unit(so3.compose(turn, tcp_q))
        return DeviceReading(
            tuple(float(v) for v in position),  # type: ignore[arg-type]
            orientation,
            c.engaged,
            c.buttons,
        )

    def render(self, wrench: tuple[float, ...], t_ns: int) -> None:
        return None  # a recording cannot be pushed

    def align(self, position: Vec3, orientation: Quat) -> None:
        """Anchor the stream's current sample on the robot's TCP (no jump when re-aligned
        mid-stream after a follower restart)."""
        current = self.commands[self._index]
        self._anchor = (np.asarray(position, dtype=float), so3.unit(orientation), current)
        self._aligned = True

    def close(self) -> None:
        return None
