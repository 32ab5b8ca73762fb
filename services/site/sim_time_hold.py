"""Received messages held until the simulated time they are due (lockstep clocks only).

On the lockstep clock, samples arrive whenever the wall clock brings them, which differs
from run to run. A lockstep site therefore never acts on a simulated-time message
(`SIM_TIMED`) when it arrives: the subscription holds it here, and the site's clock releases
it at the start of the first cycle at or after its due time, on the loop's own thread, in
an order that depends only on the messages. The due time is

    sim_time_ns + (0 from the driver or this site, the lockstep lookahead from any other)
                + the injected network delay, decided in simulated time (seeded)

The lookahead lets the driver (the follower) run several cycles per hand-off: a
participant's output of time t is needed at the driver only at t + lookahead, by which time
the driver has waited for the participant's ack (see lockstep). With a lookahead of one
cycle this is the plain lockstep: the follower applies at tick k the command of tick k - 1.
"""

from __future__ import annotations

import heapq
import itertools
import threading
from collections.abc import Callable

Deliver = Callable[[], None]


class SimTimeHold:
    """A heap of (due time, sim time, key, seq) -> delivery, released by `run_until`."""

    def __init__(self, own_epoch: int, driver_epoch: int | None = None, lag_peer_ns: int = 0):
        self.own_epoch = own_epoch
        self.driver_epoch = driver_epoch
        """Epoch of the lockstep driver (a participant learns it from the first tick)."""
        self.lag_peer_ns = lag_peer_ns
        self._heap: list[tuple[int, int, str, int, int, Deliver]] = []
        self._order = itertools.count()
        self._lock = threading.Lock()
        self.released = 0
        self.dropped = 0
        """Held messages the injected network model dropped."""

    def lag_ns(self, sender_epoch: int) -> int:
        """0 for the driver's and this site's own messages, the lookahead for a peer's."""
        if sender_epoch == self.own_epoch or self.driver_epoch in (None, sender_epoch):
            return 0
        return self.lag_peer_ns

    def hold(self, due_ns: int, sim_time_ns: int, key: str, seq: int, deliver: Deliver) -> None:
        """Deliver at the first `run_until` at or after `due_ns` (any thread)."""
        item = (due_ns, sim_time_ns, key, seq, next(self._order), deliver)
        with self._lock:
            heapq.heappush(self._heap, item)

    @property
    def pending(self) -> int:
        return len(self._heap)

    def run_until(self, now_ns: int) -> int:
        """Deliver, in due order, everything due at `now_ns`; returns how many."""
        count = 0
        heap, lock = self._heap, self._lock
        while True:
            with lock:
                if not heap or heap[0][0] > now_ns:
                    break
                deliver = heapq.heappop(heap)[-1]
            deliver()
            count += 1
        self.released += count
        return count
