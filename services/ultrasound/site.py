"""The ultrasound site on Zenoh: the probe's view of the ground truth at 25 Hz.

It runs in a process of its own, at a lower CPU priority than the follower, so the 1 kHz
control loop never waits for an image. The FollowerState handler only keeps the latest state
(the delivery thread must not block); a fixed-rate loop on the site's clock renders from it,
publishes an UltrasoundFrame on `pleura/{session}/follower/us` and, on
`pleura/{session}/exam/events`, `us.frame_valid` / `us.frame_invalid` at each change of the
frame verdict and `us.valid_acquisition` once the valid frames have lasted 2 s.

Out of contact the frames are still published, with an all-zero image. Before the first
FollowerState, and while the last one is older than `state_timeout_s` (wall clock; the
follower has stopped), nothing is published. With the lockstep clock the loop runs at the
frame rate of simulated time: frames and events follow simulated time, each frame shows the
follower's state of its own instant, and the ticks in between are only acknowledged.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from schemas import ExamEvent, FollowerState, UltrasoundFrame
from services.site.qos import StreamKind
from services.site.rate_loop import FixedRateLoop
from services.site.sim_time_ring import SimTimeRing
from services.site.site import Site
from services.ultrasound.acquisition_hold import AcquisitionHold
from services.ultrasound.simulator import UltrasoundSimulator

log = logging.getLogger("pleura.ultrasound")


class UltrasoundSite:
    def __init__(
        self,
        site: Site,
        simulator: UltrasoundSimulator,
        rate_hz: float = 25.0,
        state_timeout_s: float = 0.5,
    ) -> None:
        self.site = site
        self.simulator = simulator
        self.period_ns = round(1e9 / rate_hz)
        self.state_timeout_ns = round(state_timeout_s * 1e9)
        self.lockstep = site.clock.name == "lockstep"
        # No GIL switch-interval change: this process has no 1 kHz thread to protect.
        self.loop = FixedRateLoop(self.period_ns, site.clock, switch_interval_s=None)
        self.hold = AcquisitionHold(simulator.rule)
        # Newest state only, pulled at the frame rate: 1 kHz of Python callbacks cost this
        # process as much as rendering did. On the lockstep clock, the state of the frame's
        # own simulated instant (the follower may be a lookahead ahead).
        self._states = (
            None
            if self.lockstep
            else site.subscribe_latest(site.keys.follower_state, FollowerState)
        )
        self._instants = (
            SimTimeRing(site.session, site.keys.follower_state, FollowerState)
            if self.lockstep
            else None
        )
        self._frames = site.publisher(site.keys.follower_us, UltrasoundFrame, StreamKind.BULK)
        self._events = site.publisher(site.keys.exam_events, ExamEvent, StreamKind.EVENT)
        site.extra_statistics = self.loop.link_statistics_fields
        self.synthesis_ns: list[int] = []
        self.published = 0
        self.in_contact = 0
        self.valid = 0
        self.failures = 0
        self.last_frame = None

    def cycle(self, k: int, deadline_ns: int) -> None:
        if self._instants is not None:
            state = self._instants.at(deadline_ns, stopped=lambda: self.loop.stopped)
        else:
            assert self._states is not None
            received = self._states.latest()
            if received is None or time.monotonic_ns() - received.recv_ns > self.state_timeout_ns:
                return
            state = received.message
        if state is None:
            return
        try:
            self._render(state, deadline_ns)
        except Exception:  # an imaging bug must not end the site
            self.failures += 1
            if self.failures <= 3 or self.failures % 1000 == 0:
                log.exception("ultrasound frame failed (#%d)", self.failures)

    def _render(self, state: FollowerState, t_ns: int) -> None:
        start = time.perf_counter_ns()
        frame = self.simulator.frame(
            np.asarray(state.tcp_position), state.tcp_orientation, np.asarray(state.wrench)
        )
        self.synthesis_ns.append(time.perf_counter_ns() - start)
        self.last_frame = frame
        v, array = frame.validity, self.simulator.array
        self._frames.publish(
            image=frame.image,
            width_m=array.width_m,
            depth_m=array.depth_m,
            probe_position=state.tcp_position,
            probe_orientation=state.tcp_orientation,
            in_contact=v.in_contact,
            pleura_visible_fraction=v.visible_fraction,
            pleura_tilt_rad=v.tilt_rad,
            valid=v.valid,
            sim_time_ns=t_ns if self.lockstep else None,
        )
        self.published += 1
        self.in_contact += v.in_contact
        self.valid += v.valid
        for event in self.hold.update(t_ns, v.valid):
            self._events.publish(
                site=self.site.name,
                kind=f"us.{event.kind}",
                detail=v.reason,
                point=None,
                values={
                    "visible_fraction": v.visible_fraction,
                    "tilt_deg": math.degrees(v.tilt_rad),
                    "held_s": event.held_s,
                },
                sim_time_ns=self.site.sim_time_ns(),
            )

    def synthesis_ms(self) -> tuple[float, float]:
        """p50, p99 of the frame synthesis time so far (ms); NaN before the first frame."""
        if not self.synthesis_ns:
            return math.nan, math.nan
        ms = np.asarray(self.synthesis_ns, float) / 1e6
        return float(np.percentile(ms, 50)), float(np.percentile(ms, 99))

    def run(self, duration_s: float | None = None) -> None:
        cycles = None if duration_s is None else int(duration_s * 1e9 / self.loop.period_ns)
        self.loop.run(self.cycle, max_cycles=cycles)

    def stop(self) -> None:
        """Safe from a signal handler: only asks the loop to end."""
        self.loop.stop()
        self.site.clock.stop()
