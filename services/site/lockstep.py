"""Lockstep over Zenoh: the follower's simulation time drives every other site.

The driver (follower) runs a cycle, then publishes a ClockTick for that time; each
participant (leader, ...) runs its cycle for that tick, seeing the follower's state of the
same tick, publishes its outputs and then a ClockAck. The driver starts the next cycle only
once every participant acknowledged the previous tick, so a run is reproducible from its seed
and goes as fast as the sites compute, not as fast as the wall clock.
"""

from __future__ import annotations

import logging
import threading
import time

from schemas import ClockAck, ClockTick
from services.site.clock import LockstepClock
from services.site.qos import StreamKind
from services.site.site import Received, Site

log = logging.getLogger("pleura.lockstep")


class LockstepDriver:
    """Clock of the driving site: time jumps to each deadline once participants caught up."""

    name = "lockstep"

    def __init__(self, participants: list[str], period_ns: int, *, stall_warn_s: float = 5.0):
        self.participants = set(participants)
        self.period_ns = period_ns
        self.stall_warn_s = stall_warn_s
        self._now = 0
        self._last_tick: int | None = None
        self._acked: dict[str, ClockAck] = {}
        self._cond = threading.Condition()
        self._stopped = False
        self._site: Site | None = None
        self.stalls = 0

    def attach(self, site: Site) -> None:
        self._site = site
        self._tick_pub = site.publisher(site.keys.clock, ClockTick, StreamKind.CONTROL)
        site.subscribe(f"{site.keys.prefix}/clock/ack/*", ClockAck, self._on_ack)

    def _on_ack(self, received: Received[ClockAck]) -> None:
        ack = received.message
        with self._cond:
            previous = self._acked.get(ack.site)
            if previous is None or ack.sim_time_ns >= previous.sim_time_ns:
                self._acked[ack.site] = ack
                self._cond.notify_all()

    def _acks_in(self) -> bool:
        target = self._last_tick if self._last_tick is not None else 0
        return all(
            p in self._acked and self._acked[p].sim_time_ns >= target for p in self.participants
        )

    def _outputs_in(self) -> bool:
        """Every sample a participant sent before its ack has arrived here too."""
        assert self._site is not None
        return all(
            samples_arrived(self._site, ack.published, ack.epoch) for ack in self._acked.values()
        )

    def _caught_up(self) -> bool:
        return self._acks_in() and self._outputs_in()

    def now_ns(self) -> int:
        return self._now

    def sleep_until(self, deadline_ns: int) -> bool:
        waited = time.monotonic()
        with self._cond:
            while not self._stopped and not self._caught_up():
                # Acks notify; the outputs they announce may still be in flight: poll briefly.
                self._cond.wait(timeout=0.0002 if self._acks_in() else 0.5)
                if time.monotonic() - waited > self.stall_warn_s:
                    self.stalls += 1
                    target = self._last_tick or 0
                    missing = [
                        p
                        for p in self.participants
                        if p not in self._acked or self._acked[p].sim_time_ns < target
                    ]
                    log.warning("lockstep waiting for %s at t=%d ns", missing, self._now)
                    waited = time.monotonic()
            if self._stopped:
                return False
            self._now = max(self._now, deadline_ns)
            return True

    def cycle_done(self, deadline_ns: int) -> None:
        assert self._site is not None
        self._last_tick = deadline_ns
        self._tick_pub.publish(
            sim_time_ns=deadline_ns,
            period_ns=self.period_ns,
            published=stream_seqs(self._site),
        )

    def stop(self) -> None:
        with self._cond:
            self._stopped = True
            self._cond.notify_all()


class LockstepParticipant(LockstepClock):
    """Clock of a driven site: advances on each ClockTick, acknowledges each cycle."""

    def __init__(self) -> None:
        super().__init__(0)
        self._site: Site | None = None
        self._ticked = threading.Event()
        self._tick: ClockTick | None = None
        self.stall_warn_s = 5.0
        self._announcing = False

    def attach(self, site: Site) -> None:
        self._site = site
        self._ack_pub = site.publisher(site.keys.clock_ack(site.name), ClockAck, StreamKind.CONTROL)
        site.subscribe(site.keys.clock, ClockTick, self._on_tick)
        self.on_cycle_done.append(self._ack)

    def _announce(self) -> None:
        # Say "ready at 0" until the driver's first tick shows it heard us.
        while not self._ticked.wait(0.1) and not self.stopped:
            self._ack(0)

    def _on_tick(self, received: Received[ClockTick]) -> None:
        self._ticked.set()
        self._tick = received.message
        self.advance_to(received.message.sim_time_ns)

    def sleep_until(self, deadline_ns: int) -> bool:
        if not self._announcing:
            # Ready only once the loop has chosen its first deadline: a tick that came
            # earlier would move "now" past it, and the loop would wait for the next tick
            # while the driver waits for the ack of this one.
            self._announcing = True
            threading.Thread(target=self._announce, name="lockstep-ready", daemon=True).start()
        if not super().sleep_until(deadline_ns):
            return False
        # The driver's state of this tick may still be in flight behind the tick: wait for it.
        assert self._site is not None
        tick, waited = self._tick, time.monotonic()
        while tick is not None and not samples_arrived(self._site, tick.published, tick.epoch):
            if self.stopped:
                return False
            if time.monotonic() - waited > self.stall_warn_s:
                log.warning("lockstep waiting for the driver's samples of t=%d ns", deadline_ns)
                waited = time.monotonic()
            time.sleep(0.0001)
        return True

    def _ack(self, deadline_ns: int) -> None:
        assert self._site is not None
        self._ack_pub.publish(
            site=self._site.name, sim_time_ns=deadline_ns, published=stream_seqs(self._site)
        )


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
