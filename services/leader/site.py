"""The leader site: reads the device every millisecond and streams the reference.

It echoes the follower's last state (epoch, seq, send time, hold time) in every command so
the follower measures RTT without clock sync, and measures its own RTT from the follower's
echo of its commands.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from schemas import FollowerState, LeaderCommand, UltrasoundFrame, VFStatus
from services.leader.device import FollowerObserver, LeaderDevice
from services.leader.exam_runner import ExamRunner
from services.leader.force_rendering import ForceRenderer
from services.site.phase_lock import PhaseLock
from services.site.qos import StreamKind
from services.site.rate_loop import FixedRateLoop
from services.site.site import Received, Site


@dataclass
class RttSamples:
    """Round trips (µs) from the follower's echo of our commands, one per new echo."""

    values: list[float] = field(default_factory=list)
    last_seq: int = -1

    def add(self, state: FollowerState, recv_ns: int, epoch: int) -> bool:
        """True when `state` echoes a command of ours not seen before (a new sample)."""
        if state.echo_epoch == epoch and state.echo_seq != self.last_seq:
            self.last_seq = state.echo_seq
            self.values.append((recv_ns - state.echo_send_time_ns) / 1e3)
            return True
        return False

    def percentile(self, q: float) -> float:
        return float(np.percentile(self.values, q)) if self.values else float("nan")

    def recent_p50_p99(self, count: int = 1000) -> tuple[float, float] | None:
        """p50 and p99 (µs) of the last `count` round trips; None before the first."""
        recent = self.values[-count:]
        if not recent:
            return None
        p50, p99 = np.percentile(recent, [50, 99])
        return float(p50), float(p99)


class LeaderSite:
    """The device at 1 kHz: its pose out as LeaderCommand, the rendered wrench back in.

    Optional parts: a ForceRenderer (default: the measured wrench plus the VF cues), a device
    that also observes the follower (the virtual operator reads the contact force and the
    ultrasound image) and an ExamRunner (the protocol, stepped from this loop).
    """

    def __init__(
        self,
        site: Site,
        device: LeaderDevice,
        rate_hz: float = 1000.0,
        rt_priority: int | None = None,
        renderer: ForceRenderer | None = None,
        exam: ExamRunner | None = None,
        expected_delay_s: float | None = None,
        phase_lock: bool = True,
    ) -> None:
        """`phase_lock`: time the commands to reach the follower just before its cycle
        (see PhaseLock); on the wall clock only (lockstep fixes the phase itself)."""
        self.site = site
        self.device = device
        self.loop = FixedRateLoop(round(1e9 / rate_hz), site.clock, realtime_priority=rt_priority)
        self.rtt = RttSamples()
        self.phase_lock = (
            PhaseLock(self.loop.period_ns) if phase_lock and site.clock.name != "lockstep" else None
        )
        self.renderer = renderer or ForceRenderer()
        self.exam = exam
        self.expected_delay_s = expected_delay_s
        if expected_delay_s is not None:
            self.renderer.set_delay(expected_delay_s)
        self._observer = device if isinstance(device, FollowerObserver) else None
        self._cmd = site.publisher(site.keys.leader_cmd, LeaderCommand, StreamKind.CONTROL)
        # Both 1 kHz streams are decoded by the loop itself, at the start of each cycle.
        self._state = site.subscribe(
            site.keys.follower_state, FollowerState, self._on_state, deferred=True
        )
        self._vf = site.subscribe(site.keys.follower_vf, VFStatus, self._on_vf, deferred=True)
        if self._observer is not None or exam is not None:
            site.subscribe(site.keys.follower_us, UltrasoundFrame, self._on_ultrasound)
        self._latest_state: Received[FollowerState] | None = None
        self._latest_vf: VFStatus | None = None
        self._aligned_to: int | None = None
        self._exam_started = False
        site.extra_statistics = self.loop.link_statistics_fields
        # what the leader measures, in its 1 Hz link statistics (a GUI, a recording)
        site.report_round_trips(site.keys.follower_state, self.rtt.recent_p50_p99)

    @property
    def latest_state(self) -> Received[FollowerState] | None:
        """The newest follower state the loop has taken in (None before the first)."""
        return self._latest_state

    # -- handlers: store, never act (state and VF run in the loop's poll) --------------
    def _on_state(self, received: Received[FollowerState]) -> None:
        if self._aligned_to != received.message.epoch:
            # First state of this follower process: index the device on its TCP.
            state = received.message
            self.device.align(state.tcp_position, state.tcp_orientation)
            self._aligned_to = state.epoch
        self._latest_state = received
        self.renderer.on_state(received.message, self.site.clock.now_ns())
        new_echo = self.rtt.add(received.message, received.recv_ns, self.site.epoch)
        if new_echo and self.phase_lock is not None:
            self.phase_lock.observe(received.message.echo_age_ns)

    def _on_vf(self, received: Received[VFStatus]) -> None:
        self._latest_vf = received.message
        self.renderer.on_vf(received.message, self.site.clock.now_ns())

    def _on_ultrasound(self, received: Received[UltrasoundFrame]) -> None:
        if self._observer is not None:
            self._observer.observe_ultrasound(received.message)
        if self.exam is not None:
            self.exam.observe_ultrasound(received.message)

    # -- the 1 kHz loop ----------------------------------------------------------------------
    def cycle(self, k: int, deadline_ns: int) -> None:
        self._state.poll()
        self._vf.poll()
        if self.phase_lock is not None:
            shift = self.phase_lock.step()
            if shift:
                self.loop.shift_phase(shift)
        t = self.site.clock.now_ns()
        echo = self._latest_state
        if echo is None:
            return  # nothing to align on yet: command nothing rather than a jump
        s = echo.message
        if self._observer is not None:
            self._observer.observe_state(s.tcp_position, s.tcp_orientation, s.wrench)
        reading = self.device.read(t)
        fields = self._cmd.fields()
        fields["echo_epoch"] = s.epoch
        fields["echo_seq"] = s.seq
        fields["echo_send_time_ns"] = s.send_time_ns
        fields["echo_age_ns"] = self.site.clock.now_ns() - echo.recv_ns
        self.device.render(self.renderer.wrench(t), t)
        fields["position"] = reading.position
        fields["orientation"] = reading.orientation
        fields["engaged"] = reading.engaged
        fields["buttons"] = reading.buttons
        fields["gripper"] = reading.gripper
        fields["sim_time_ns"] = t if self.site.clock.name == "lockstep" else None
        self._cmd.send_fields(fields)
        if k % 1000 == 999 and self.expected_delay_s is None:
            self._update_delay()
        if self.exam is not None:
            if not self._exam_started:
                self.exam.start(t)
                self._exam_started = True
            self.exam.cycle(t, s, self._latest_vf)

    def _update_delay(self) -> None:
        """The renderer's one-way delay from the recent round trips (RTT / 2)."""
        recent = self.rtt.values[-500:]
        if recent:
            self.renderer.set_delay(float(np.median(recent)) / 2e6)

    def run(self, duration_s: float | None = None) -> None:
        cycles = None if duration_s is None else int(duration_s * 1e9 / self.loop.period_ns)
        self.loop.run(self.cycle, max_cycles=cycles)

    def run_exam(self, timeout_s: float | None = None, linger_s: float = 1.0) -> None:
        """Until the exam is done (plus `linger_s` for the retract), or `timeout_s`."""
        assert self.exam is not None, "run_exam needs an ExamRunner"
        exam, period = self.exam, self.loop.period_ns
        limit = None if timeout_s is None else int(timeout_s * 1e9 / period)
        linger = int(linger_s * 1e9 / period)
        done_at: list[int] = []

        def body(k: int, deadline_ns: int) -> None:
            self.cycle(k, deadline_ns)
            if exam.finished and not done_at:
                done_at.append(k)
            if (done_at and k - done_at[0] >= linger) or (limit is not None and k >= limit):
                self.loop.stop()

        self.loop.run(body)
        if not exam.finished:
            exam.abort(self.site.clock.now_ns(), "stopped before the exam was done")

    def stop(self) -> None:
        self.loop.stop()
        self.site.clock.stop()
