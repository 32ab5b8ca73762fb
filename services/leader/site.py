"""The leader site: reads the device every millisecond and streams the reference.

It echoes the follower's last state (epoch, seq, send time, hold time) in every command so
the follower measures RTT without clock sync, and measures its own RTT from the follower's
echo of its commands.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from schemas import FollowerState, LeaderCommand
from services.leader.device import LeaderDevice
from services.site.qos import StreamKind
from services.site.rate_loop import FixedRateLoop
from services.site.site import Received, Site


@dataclass
class RttSamples:
    """Round trips (µs) from the follower's echo of our commands, one per new echo."""

    values: list[float] = field(default_factory=list)
    last_seq: int = -1

    def add(self, state: FollowerState, recv_ns: int, epoch: int) -> None:
        if state.echo_epoch == epoch and state.echo_seq != self.last_seq:
            self.last_seq = state.echo_seq
            self.values.append((recv_ns - state.echo_send_time_ns) / 1e3)

    def percentile(self, q: float) -> float:
        return float(np.percentile(self.values, q)) if self.values else float("nan")


class LeaderSite:
    def __init__(
        self,
        site: Site,
        device: LeaderDevice,
        rate_hz: float = 1000.0,
        rt_priority: int | None = None,
    ) -> None:
        self.site = site
        self.device = device
        self.loop = FixedRateLoop(round(1e9 / rate_hz), site.clock, realtime_priority=rt_priority)
        self.rtt = RttSamples()
        self._cmd = site.publisher(site.keys.leader_cmd, LeaderCommand, StreamKind.CONTROL)
        self._state = site.subscribe(site.keys.follower_state, FollowerState, self._on_state)
        self._latest_state: Received[FollowerState] | None = None
        self._aligned_to: int | None = None
        site.extra_statistics = self.loop.link_statistics_fields

    def _on_state(self, received: Received[FollowerState]) -> None:
        if self._aligned_to != received.message.epoch:
            # First state of this follower process: index the device on its TCP.
            state = received.message
            self.device.align(state.tcp_position, state.tcp_orientation)
            self._aligned_to = state.epoch
        self._latest_state = received
        self.rtt.add(received.message, received.recv_ns, self.site.epoch)

    def cycle(self, k: int, deadline_ns: int) -> None:
        t = self.site.clock.now_ns()
        echo = self._latest_state
        if echo is None:
            return  # nothing to align on yet: command nothing rather than a jump
        reading = self.device.read(t)
        s = echo.message
        fields = {
            "echo_epoch": s.epoch,
            "echo_seq": s.seq,
            "echo_send_time_ns": s.send_time_ns,
            "echo_age_ns": time.monotonic_ns() - echo.recv_ns,
        }
        self.device.render(s.wrench, t)
        self._cmd.send(
            position=reading.position,
            orientation=reading.orientation,
            engaged=reading.engaged,
            buttons=reading.buttons,
            sim_time_ns=t if self.site.clock.name == "lockstep" else None,
            **fields,
        )

    def run(self, duration_s: float | None = None) -> None:
        cycles = None if duration_s is None else int(duration_s * 1e9 / self.loop.period_ns)
        self.loop.run(self.cycle, max_cycles=cycles)

    def stop(self) -> None:
        self.loop.stop()
        self.site.clock.stop()
