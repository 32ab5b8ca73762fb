"""The follower site's 1 kHz loop on Zenoh.

Bring-up stage: the follower echoes the accepted reference as its state, without physics,
through the same interfaces the simulated robot and the safety layer plug into.
"""

from __future__ import annotations

import time

from schemas import EStop, FollowerState, LeaderCommand
from services.site.qos import StreamKind
from services.site.rate_loop import FixedRateLoop
from services.site.site import Received, Site

IDENTITY = (1.0, 0.0, 0.0, 0.0)
ZEROS7 = [0.0] * 7


class EchoFollowerSite:
    """Publishes FollowerState every cycle with the last accepted command echoed."""

    def __init__(self, site: Site, rate_hz: float = 1000.0, rt_priority: int | None = None) -> None:
        self.site = site
        self.loop = FixedRateLoop(round(1e9 / rate_hz), site.clock, realtime_priority=rt_priority)
        self._commands = site.subscribe(site.keys.leader_cmd, LeaderCommand, maxlen=64)
        self._estop = site.subscribe(site.keys.estop, EStop, self._on_estop)
        self._state = site.publisher(site.keys.follower_state, FollowerState, StreamKind.CONTROL)
        self.estopped = False
        self._last: Received[LeaderCommand] | None = None
        self.position = (0.55, 0.0, 0.45)
        self.orientation = IDENTITY
        site.extra_statistics = self._loop_statistics

    def _on_estop(self, received: Received[EStop]) -> None:
        if received.message.engaged and not self.estopped:
            self.estopped = True
            self.site.event("safety.estop", detail=received.message.reason)

    def _loop_statistics(self) -> dict[str, float]:
        stats = self.loop.statistics()
        return {
            "loop_cycles": stats.cycles,
            "loop_deadline_misses": stats.misses + stats.skipped,
            "loop_jitter_us_p99": stats.lateness_us_p99,
        }

    def cycle(self, k: int, deadline_ns: int) -> None:
        for received in self._commands.drain():
            self._last = received
        last = self._last
        mode = "idle"
        echo: dict[str, int] = {}
        if last is not None:
            cmd = last.message
            echo = {
                "echo_epoch": cmd.epoch,
                "echo_seq": cmd.seq,
                "echo_send_time_ns": cmd.send_time_ns,
                "echo_age_ns": time.monotonic_ns() - last.recv_ns,
            }
            if not self.estopped and cmd.engaged:
                self.position, self.orientation = cmd.position, cmd.orientation
                mode = "engaged"
        if self.estopped:
            mode = "estop"
        self._state.send(
            q=ZEROS7,
            dq=ZEROS7,
            tau=ZEROS7,
            tcp_position=self.position,
            tcp_orientation=self.orientation,
            wrench=(0.0,) * 6,
            reference_position=self.position,
            reference_orientation=self.orientation,
            constrained_position=self.position,
            constrained_orientation=self.orientation,
            mode=mode,
            link_quality="excellent" if last is not None else "lost",
            sim_time_ns=deadline_ns if self.site.clock.name == "lockstep" else None,
            **echo,
        )

    def run(self, duration_s: float | None = None) -> None:
        cycles = None if duration_s is None else int(duration_s * 1e9 / self.loop.period_ns)
        self.loop.run(self.cycle, max_cycles=cycles)

    def stop(self) -> None:
        self.loop.stop()
        self.site.clock.stop()
