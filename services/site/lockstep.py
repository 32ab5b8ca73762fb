"""Lockstep over Zenoh: the follower's simulation time drives every other site.

The driver (follower) runs a quantum of cycles, then publishes a ClockTick for the last of
them; each participant (leader, ultrasound) runs its cycles up to that tick, publishes its
outputs and then a ClockAck. The driver starts the next quantum only once every participant
acknowledged the previous one, so a run is reproducible from its seed and goes as fast as
the sites compute, not as fast as the wall clock.

Every simulated-time message is handled at its due time, not when it arrives (SimTimeHold):
the driver's at its own simulated time, any other site's one lookahead later. The lookahead
(at least one quantum) is what makes a quantum of several cycles causal: the follower at time
t applies the leader's command of t - lookahead, which the leader computed in an earlier
quantum; the driver waits for the acks of everything up to there and no further. The leader
sees the follower's state of the same time (the follower is ahead), and the ultrasound
frames one lookahead late.

- quantum 1, lookahead 1 is the plain lockstep: the follower at tick k holds the leader's
  command of tick k - 1, and the sites take turns every cycle.
- a larger quantum saves hand-offs (each costs a few hundred microseconds of wall time
  across three processes, more than a cycle's own work) for that much command latency;
- a lookahead of two quanta lets the follower run one quantum while the leader and the
  ultrasound run the previous one: both cores busy, for twice the latency.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass

from schemas import ClockAck, ClockTick
from services.site.clock import LockstepClock
from services.site.qos import StreamKind
from services.site.sim_time_hold import SimTimeHold
from services.site.site import Received, Site

log = logging.getLogger("pleura.lockstep")

FIRST_TICK = "lockstep: first tick"
"""Logged by the driver with the system-wide monotonic time (a trial's wall clock starts)."""


@dataclass
class HandOffWaits:
    """Wall time a lockstep loop spent waiting at hand-offs: first for the other side's
    hand-off (the acks, or the tick), then for the samples it announced. What tells a
    user whether a larger quantum or lookahead would pay (docs/lockstep.md)."""

    handoff_s: float = 0.0
    samples_s: float = 0.0

    def add(self, start: float, handoff_in: float, end: float) -> None:
        self.handoff_s += handoff_in - start
        self.samples_s += end - handoff_in

    def describe(self, handoff: str) -> str:
        return f"waited {self.handoff_s:.2f} s for {handoff}, {self.samples_s:.2f} s for samples"


class LockstepDriver:
    """Clock of the driving site: time jumps to each deadline once participants caught up."""

    name = "lockstep"

    def __init__(
        self,
        participants: list[str],
        period_ns: int,
        *,
        quantum: int = 1,
        lookahead: int | None = None,
        stall_warn_s: float = 5.0,
    ):
        """`quantum`: cycles per hand-off; `lookahead`: cycles a participant's output takes
        to apply at the driver (default: one quantum; never less)."""
        lookahead = quantum if lookahead is None else lookahead
        if quantum < 1:
            raise ValueError(f"lockstep quantum must be at least one cycle, not {quantum}")
        if lookahead < quantum:
            raise ValueError(
                f"lockstep lookahead ({lookahead} cycles) must be at least the quantum "
                f"({quantum}): a participant's output would be needed before it was computed"
            )
        self.participants = set(participants)
        self.period_ns = period_ns
        self.quantum = quantum
        self.quantum_ns = quantum * period_ns
        self.lookahead = lookahead
        self.lookahead_ns = lookahead * period_ns
        self.stall_warn_s = stall_warn_s
        self._now = 0
        self._acked: dict[str, ClockAck] = {}
        self._cond = threading.Condition()
        self._stopped = False
        self._site: Site | None = None
        self._hold: SimTimeHold | None = None
        self.stalls = 0
        self.ticks = 0
        self.waits = HandOffWaits()

    def attach(self, site: Site) -> None:
        self._site = site
        self._hold = site.enable_sim_hold(site.epoch, self.lookahead_ns)
        self._tick_pub = site.publisher(site.keys.clock, ClockTick, StreamKind.CONTROL)
        site.subscribe(f"{site.keys.prefix}/clock/ack/*", ClockAck, self._on_ack)

    def _on_ack(self, received: Received[ClockAck]) -> None:
        ack = received.message
        with self._cond:
            previous = self._acked.get(ack.site)
            if previous is None or ack.sim_time_ns >= previous.sim_time_ns:
                self._acked[ack.site] = ack
                self._cond.notify_all()

    def _missing(self, deadline_ns: int) -> list[str]:
        """Participants whose outputs the cycle at `deadline_ns` needs but has not got: the
        ones of every cycle up to one lookahead before it."""
        need = deadline_ns - self.lookahead_ns
        return [
            p
            for p in self.participants
            if p not in self._acked or self._acked[p].sim_time_ns < max(0, need)
        ]

    def _outputs_in(self) -> bool:
        """Every sample a participant sent before its ack has arrived here too."""
        assert self._site is not None
        return all(
            samples_arrived(self._site, ack.published, ack.epoch) for ack in self._acked.values()
        )

    def now_ns(self) -> int:
        return self._now

    def sleep_until(self, deadline_ns: int) -> bool:
        waited = start = time.monotonic()
        acks_at = None
        with self._cond:
            while not self._stopped:
                acks_in = not self._missing(deadline_ns)
                if acks_in and acks_at is None:
                    acks_at = time.monotonic()
                if acks_in and self._outputs_in():
                    break
                # Acks notify; the outputs they announce may still be in flight: poll briefly.
                self._cond.wait(timeout=0.0002 if acks_in else 0.5)
                if time.monotonic() - waited > self.stall_warn_s:
                    self.stalls += 1
                    missing = self._missing(deadline_ns)
                    log.warning("lockstep waiting for %s at t=%d ns", missing, self._now)
                    waited = time.monotonic()
            if self._stopped:
                return False
            self._now = max(self._now, deadline_ns)
        if self.ticks:
            self.waits.add(start, acks_at or start, time.monotonic())
        assert self._hold is not None
        self._hold.run_until(self._now)
        return True

    def cycle_done(self, deadline_ns: int) -> None:
        if deadline_ns % self.quantum_ns:
            return  # within the quantum: no hand-off
        assert self._site is not None
        with self._cond:
            relayed = {str(a.epoch): dict(a.published) for a in self._acked.values()}
        if not self.ticks:
            log.info("%s at monotonic %.6f s", FIRST_TICK, time.monotonic())
        self.ticks += 1
        published = stream_seqs(self._site)
        self._site.flush_held()  # the quantum's states, one sample per stream, before the tick
        self._tick_pub.publish(
            sim_time_ns=deadline_ns,
            period_ns=self.period_ns,
            quantum=self.quantum,
            lookahead=self.lookahead,
            published=published,
            relayed=relayed,
        )

    def stop(self) -> None:
        with self._cond:
            self._stopped = True
            self._cond.notify_all()

    def report(self) -> str:
        return f"lockstep: {self.ticks} ticks; {self.waits.describe('acks')}"


class LockstepParticipant(LockstepClock):
    """Clock of a driven site: runs its cycles up to each ClockTick, acknowledges each tick.

    The base clock's time is how far the driver allows this site to go (the last tick);
    `now_ns` is the deadline of the cycle being run. The site acknowledges a tick when its
    loop is about to wait past it: every cycle up to the tick has then run. So a site with a
    slower loop than the driver's (the ultrasound at 25 Hz) only answers the ticks in
    between, and runs no cycle of its own for them."""

    def __init__(self) -> None:
        super().__init__(0)
        self._site: Site | None = None
        self._hold: SimTimeHold | None = None
        self._ticked = threading.Event()
        self._tick: ClockTick | None = None
        self._cycle_ns = 0
        self._acked_ns = 0
        self.stall_warn_s = 5.0
        self._announcing = False
        self.acks = 0
        self.waits = HandOffWaits()
        self._first_tick_at = 0.0

    def attach(self, site: Site) -> None:
        self._site = site
        self._hold = site.enable_sim_hold(None, 0)  # the driver is known from its first tick
        self._ack_pub = site.publisher(site.keys.clock_ack(site.name), ClockAck, StreamKind.CONTROL)
        site.subscribe(site.keys.clock, ClockTick, self._on_tick)

    def now_ns(self) -> int:
        return self._cycle_ns

    def _announce(self) -> None:
        # Say "ready at 0" until the driver's first tick shows it heard us.
        while not self._ticked.wait(0.1) and not self.stopped:
            self._ack(0)

    def _on_tick(self, received: Received[ClockTick]) -> None:
        tick = received.message
        hold = self._hold
        if hold is not None and hold.driver_epoch != tick.epoch:
            hold.driver_epoch = tick.epoch
            hold.lag_peer_ns = tick.lookahead * tick.period_ns
        self._tick = tick
        if not self._ticked.is_set():
            self._first_tick_at = time.monotonic()
        self._ticked.set()
        self.advance_to(tick.sim_time_ns)

    def sleep_until(self, deadline_ns: int) -> bool:
        if not self._announcing:
            self._announcing = True
            threading.Thread(target=self._announce, name="lockstep-ready", daemon=True).start()
        start = time.monotonic()
        if not self._wait_for_tick(deadline_ns):
            return False
        ticked = time.monotonic()
        # The driver's samples up to this tick, and its peers' up to the one before, may
        # still be in flight behind the tick: wait for them.
        assert self._site is not None and self._hold is not None
        tick, waited = self._tick, time.monotonic()
        while tick is not None and not self._tick_samples_in(tick):
            if self.stopped:
                return False
            if time.monotonic() - waited > self.stall_warn_s:
                log.warning("lockstep waiting for the samples of t=%d ns", deadline_ns)
                waited = time.monotonic()
            time.sleep(0.0001)
        self._cycle_ns = deadline_ns
        if self._tick is not None:  # from the first tick on: before it, the stack starts
            self.waits.add(max(start, self._first_tick_at), ticked, time.monotonic())
        self._hold.run_until(deadline_ns)
        return True

    def report(self) -> str:
        return f"lockstep: {self.acks} acks; {self.waits.describe('ticks')}"

    def _tick_samples_in(self, tick: ClockTick) -> bool:
        assert self._site is not None
        if not samples_arrived(self._site, tick.published, tick.epoch):
            return False
        own = self._site.epoch
        return all(
            samples_arrived(self._site, seqs, int(epoch))
            for epoch, seqs in tick.relayed.items()
            if int(epoch) != own
        )

    def _wait_for_tick(self, deadline_ns: int) -> bool:
        """Until the driver allows `deadline_ns`. A tick short of it is acknowledged up to
        the cycle before the deadline: this site sends nothing before its next cycle, so a
        slower loop than the driver's (the ultrasound's 40 ms) answers once per cycle of its
        own, not once per tick."""
        cond = self._cond
        while True:
            with cond:
                while not self._stopped and self._now < deadline_ns and self._now <= self._acked_ns:
                    cond.wait(timeout=0.5)
                if self._stopped:
                    return False
                if self._now >= deadline_ns:
                    return True
                tick = self._tick  # a tick short of the deadline, not yet acknowledged
                acked = deadline_ns - tick.period_ns if tick is not None else self._now
            self._ack(acked)  # outside the lock: the tick handler needs it
            self._acked_ns = acked

    @property
    def granted_ns(self) -> int:
        """The last tick's time: how far this site may run."""
        return self._now

    def _ack(self, deadline_ns: int) -> None:
        assert self._site is not None
        published = stream_seqs(self._site)
        self._site.flush_held()  # the outputs of the cycles acknowledged, before the ack
        self._ack_pub.publish(site=self._site.name, sim_time_ns=deadline_ns, published=published)
        self.acks += 1


def stream_seqs(site: Site) -> dict[str, int]:
    """Last sequence number of each stream `site` publishes, the clock's own keys left out."""
    return {k: v for k, v in site.published_seqs().items() if "/clock/" not in k}


def samples_arrived(site: Site, published: dict[str, int], epoch: int) -> bool:
    """Every sample the sender `epoch` announced on a key `site` subscribes to has arrived."""
    for key, seq in published.items():
        got = site.received_seq(key, epoch)
        if got is not None and got < seq:
            return False
    return True
