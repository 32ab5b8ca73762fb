"""Release of delayed samples on time: a timer thread of its own, not the 1 kHz loop.

A heap of (release_ns, seq, deliver). The thread sleeps on a condition variable until a
margin before the earliest release, then yields in a short spin until the release time and
delivers every item that is due in one batch. The margin is a running 90th percentile of
how late this machine's timed waits wake (typically 30-80 us) plus 10 us, within
`spin_min_ns`..`spin_max_ns` (20-200 us), so the spin costs a few tens of us per release
(about 5 % of a core at 1 kHz) and the error stays well below 0.5 ms. Items due at the same
time keep the order they were scheduled in. An exception in `deliver()` is logged and
counted; it never stops the thread.

On a loaded machine the timed wake-ups of an ordinary thread can be late by several ms, so
on Linux the thread asks for real-time priority (SCHED_FIFO, `PLEURA_NET_RT_PRIORITY`,
default 10; 0 never asks), as robot control loops commonly do. Without the permission it
stays an ordinary thread (logged once). It only ever spins for the short margin, and Linux's
RT throttling bounds it in any case.

`SteppedDelayLine` is the same heap without a thread, for simulated (lockstep) time and for
tests: whoever owns the clock calls `run_until(now_ns)`.
"""

from __future__ import annotations

import ctypes
import heapq
import itertools
import logging
import os
import sys
import threading
import time
from collections.abc import Callable
from typing import Protocol

import numpy as np

log = logging.getLogger("pleura.net")

RT_PRIORITY_ENV = "PLEURA_NET_RT_PRIORITY"
_PR_SET_TIMERSLACK = 29
_DEFAULT_RT_PRIORITY = 10
_rt_refused_logged = False


def default_rt_priority() -> int:
    """The SCHED_FIFO priority release threads ask for (0: none), from the environment."""
    text = os.environ.get(RT_PRIORITY_ENV, "").strip().lower()
    if text in ("", "default"):
        return _DEFAULT_RT_PRIORITY
    if text in ("off", "no", "none", "false"):
        return 0
    try:
        return max(0, int(text))
    except ValueError:
        log.warning(
            "%s=%r is not an integer; using %d", RT_PRIORITY_ENV, text, _DEFAULT_RT_PRIORITY
        )
        return _DEFAULT_RT_PRIORITY


def tighten_timer_slack() -> bool:
    """Ask Linux for 1 ns timer slack on the calling thread (default 50 us), so timed waits
    wake within ~20 us and the final spin, which holds the GIL, stays short. No privilege
    needed; False where unavailable."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_TIMERSLACK, 1, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def try_realtime(priority: int) -> bool:
    """Put the calling thread on SCHED_FIFO `priority`; False if not allowed/available."""
    global _rt_refused_logged
    if priority <= 0 or not hasattr(os, "sched_setscheduler"):
        return False
    try:
        low, high = (
            os.sched_get_priority_min(os.SCHED_FIFO),
            os.sched_get_priority_max(os.SCHED_FIFO),
        )
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(min(high, max(low, priority))))
    except OSError as exc:
        if not _rt_refused_logged:
            _rt_refused_logged = True
            log.info("delay line runs at normal priority (SCHED_FIFO refused: %s)", exc)
        return False
    return True


Deliver = Callable[[], None]


class Scheduler(Protocol):
    """Where the network injector hands the samples it delays."""

    def schedule(self, release_ns: int, deliver: Deliver) -> None: ...

    def close(self) -> None: ...


def _call(deliver: Deliver, counters: _Counters) -> None:
    try:
        deliver()
    except Exception:
        counters.failed += 1
        if counters.failed <= 5 or counters.failed % 1000 == 0:
            log.exception("delayed delivery failed (#%d)", counters.failed)


class _Counters:
    __slots__ = ("delivered", "discarded", "failed", "overflow")

    def __init__(self) -> None:
        self.delivered = 0
        self.failed = 0
        self.discarded = 0
        self.overflow = 0


class DelayLine(_Counters):
    """Wall-clock (CLOCK_MONOTONIC) release thread; `schedule` is safe from any thread."""

    def __init__(
        self,
        name: str = "pleura-delay-line",
        *,
        spin_max_ns: int = 200_000,
        spin_min_ns: int = 20_000,
        max_pending: int = 1 << 20,
        history: int = 1 << 16,
        rt_priority: int | None = None,
    ) -> None:
        super().__init__()
        self.rt_priority = default_rt_priority() if rt_priority is None else rt_priority
        self.realtime = False
        """Whether the release thread got SCHED_FIFO."""
        self.fine_timer = False
        """Whether the release thread got 1 ns timer slack."""
        self._started = threading.Event()
        self.spin_max_ns = spin_max_ns
        self.spin_min_ns = spin_min_ns
        self.max_pending = max_pending
        self._heap: list[tuple[int, int, Deliver]] = []
        self._seq = itertools.count()
        self._cond = threading.Condition(threading.Lock())
        self._closed = False
        self._margin_ns = 100_000
        self._wake_q90_ns = 90_000.0
        self._lateness = np.zeros(history, dtype=np.int64)
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()
        self._started.wait(1.0)

    # -- producer side --------------------------------------------------------------------
    def schedule(self, release_ns: int, deliver: Deliver) -> None:
        with self._cond:
            if self._closed:
                self.discarded += 1
                return
            heap = self._heap
            if len(heap) >= self.max_pending:
                self.overflow += 1
                return
            item = (release_ns, next(self._seq), deliver)
            heapq.heappush(heap, item)
            if heap[0] is item:
                self._cond.notify()

    @property
    def pending(self) -> int:
        return len(self._heap)

    @property
    def running(self) -> bool:
        """Whether the release thread is alive (False once `close` has stopped it)."""
        return self._thread.is_alive()

    @property
    def margin_us(self) -> float:
        """How early the thread currently wakes before a release (then spins)."""
        return self._margin_ns / 1e3

    def lateness_us(self, percentiles: tuple[float, ...] = (50.0, 99.0)) -> list[float]:
        """Delivery time minus release time over the last deliveries, in us."""
        n = min(self.delivered, len(self._lateness))
        if n == 0:
            return [0.0 for _ in percentiles]
        values = self._lateness[:n] / 1e3
        return [float(v) for v in np.percentile(values, percentiles)]

    def close(self, timeout_s: float = 2.0) -> None:
        """Stop the thread; samples still waiting are discarded (and counted)."""
        with self._cond:
            if self._closed:
                return
            self._closed = True
            self.discarded += len(self._heap)
            self._heap.clear()
            self._cond.notify()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout_s)

    # -- release thread ---------------------------------------------------------------------
    def _adapt(self, overshoot_ns: int) -> None:
        """Track the 90th percentile of how late timed waits wake (a stochastic quantile
        estimate: outliers of a loaded machine move it by one step only) and wake that much
        early next time."""
        q = self._wake_q90_ns
        step = 2_000.0
        q += step * 0.9 if overshoot_ns > q else -step * 0.1
        self._wake_q90_ns = min(float(self.spin_max_ns), max(0.0, q))
        margin = int(self._wake_q90_ns) + 10_000
        self._margin_ns = min(self.spin_max_ns, max(self.spin_min_ns, margin))

    def _run(self) -> None:
        self.fine_timer = tighten_timer_slack()
        self.realtime = try_realtime(self.rt_priority)
        self._started.set()
        heap = self._heap
        cond = self._cond
        now_ns = time.monotonic_ns
        history = len(self._lateness)
        while True:
            with cond:
                while True:
                    if self._closed:
                        return
                    if not heap:
                        cond.wait()
                        continue
                    release = heap[0][0]
                    wake = release - self._margin_ns
                    now = now_ns()
                    if now >= wake:
                        break
                    if not cond.wait((wake - now) / 1e9):
                        self._adapt(now_ns() - wake)
            # Short spin to the release time, yielding the GIL to other threads.
            while now_ns() < release:
                os.sched_yield()  # releases the GIL; time.sleep(0) would cost ~60 us
            with cond:
                now = now_ns()
                batch = []
                while heap and heap[0][0] <= now:
                    batch.append(heapq.heappop(heap))
            for release_ns, _, deliver in batch:
                self._lateness[self.delivered % history] = now_ns() - release_ns
                self.delivered += 1
                _call(deliver, self)


class SteppedDelayLine(_Counters):
    """The same release order driven by someone else's clock (lockstep time, tests)."""

    def __init__(self) -> None:
        super().__init__()
        self._heap: list[tuple[int, int, Deliver]] = []
        self._seq = itertools.count()
        self._lock = threading.Lock()
        self._closed = False

    def schedule(self, release_ns: int, deliver: Deliver) -> None:
        with self._lock:
            if self._closed:
                self.discarded += 1
                return
            heapq.heappush(self._heap, (release_ns, next(self._seq), deliver))

    @property
    def pending(self) -> int:
        return len(self._heap)

    def next_release_ns(self) -> int | None:
        with self._lock:
            return self._heap[0][0] if self._heap else None

    def run_until(self, now_ns: int) -> int:
        """Deliver, in order, everything due at `now_ns`; returns how many were delivered."""
        count = 0
        while True:
            with self._lock:
                if not self._heap or self._heap[0][0] > now_ns:
                    return count
                _, _, deliver = heapq.heappop(self._heap)
            self.delivered += 1
            count += 1
            _call(deliver, self)

    def close(self) -> None:
        with self._lock:
            self._closed = True
            self.discarded += len(self._heap)
            self._heap.clear()
