"""Clocks that drive the sites: wall-clock real time, or a simulated lockstep time.

Algorithms never read a clock; the site loop passes time in. A `LockstepClock` advances only
when told to (by the follower's simulation, locally or over Zenoh), so unattended studies run
faster than real time and reproduce from their seed.
"""

from __future__ import annotations

import threading
import time
from typing import Protocol


class Clock(Protocol):
    name: str

    def now_ns(self) -> int:
        """Current time of this clock (monotonic)."""
        ...

    def sleep_until(self, deadline_ns: int) -> bool:
        """Block until the clock reaches `deadline_ns`; False once the clock is stopped."""
        ...

    def cycle_done(self, deadline_ns: int) -> None:
        """Called by a fixed-rate loop after the cycle scheduled at `deadline_ns` ran."""
        ...

    def stop(self) -> None: ...


class WallClock:
    """Real time from CLOCK_MONOTONIC; sleeps with the OS timer (no busy wait)."""

    name = "wall"

    def __init__(self) -> None:
        self._stopped = threading.Event()

    def now_ns(self) -> int:
        return time.monotonic_ns()

    def sleep_until(self, deadline_ns: int) -> bool:
        while not self._stopped.is_set():
            remaining = deadline_ns - time.monotonic_ns()
            if remaining <= 0:
                return True
            # Sleep in slices of at most 50 ms so stop() is honoured promptly.
            time.sleep(min(remaining, 50_000_000) / 1e9)
        return False

    def cycle_done(self, deadline_ns: int) -> None:
        return None

    def stop(self) -> None:
        self._stopped.set()

    @property
    def stopped(self) -> bool:
        return self._stopped.is_set()


class LockstepClock:
    """Simulated time that moves only through `advance_to`.

    A loop on it blocks in `sleep_until` until someone has advanced the clock past its next
    deadline, and reports each finished cycle through `on_cycle_done`. Over Zenoh,
    `LockstepParticipant` builds on it; it keeps the advanced time as what the driver allows
    and acknowledges ticks itself (see lockstep).
    """

    name = "lockstep"

    def __init__(self, start_ns: int = 0) -> None:
        self._now = start_ns
        self._cond = threading.Condition()
        self._stopped = False
        self.on_cycle_done: list = []

    def now_ns(self) -> int:
        return self._now

    def advance_to(self, t_ns: int) -> None:
        with self._cond:
            if t_ns > self._now:
                self._now = t_ns
                self._cond.notify_all()

    def sleep_until(self, deadline_ns: int) -> bool:
        with self._cond:
            while self._now < deadline_ns and not self._stopped:
                self._cond.wait(timeout=0.5)
            return not self._stopped

    def cycle_done(self, deadline_ns: int) -> None:
        for callback in self.on_cycle_done:
            callback(deadline_ns)

    def stop(self) -> None:
        with self._cond:
            self._stopped = True
            self._cond.notify_all()

    @property
    def stopped(self) -> bool:
        return self._stopped
