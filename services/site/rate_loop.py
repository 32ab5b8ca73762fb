"""A drift-free fixed-rate loop with absolute deadlines, miss counting and jitter figures.

Deadlines are t0 + k·period, never "now + period", so the rate does not drift. A cycle that
starts more than one period after its deadline is a miss. When the loop falls several periods
behind it skips the cycles it can no longer run on time (counted as skipped, and as misses)
instead of bursting through them.
"""

from __future__ import annotations

import gc
import logging
import os
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from services.site.clock import Clock, WallClock

log = logging.getLogger("pleura.loop")


@dataclass
class LoopStatistics:
    cycles: int
    misses: int
    skipped: int
    lateness_us_p50: float
    lateness_us_p99: float
    lateness_us_max: float
    period_jitter_us_p99: float

    @property
    def miss_pct(self) -> float:
        scheduled = self.cycles + self.skipped
        return 100.0 * (self.misses + self.skipped) / scheduled if scheduled else 0.0

    def as_dict(self) -> dict[str, float]:
        d = dict(self.__dict__)
        d["miss_pct"] = self.miss_pct
        return d


def freeze_heap() -> None:
    """Collect, then move everything allocated so far out of the cyclic collector's reach.

    What a site has allocated by the time it runs (modules, pydantic, numpy, Zenoh) lives as
    long as the process. A full collection that scans it all holds the GIL for 5–25 ms here:
    missed cycles for a loop, late releases for the delay line. Once frozen, a collection
    scans only what came after. Only the first call in a process pays for a full scan."""
    gc.collect()
    gc.freeze()


def make_thread_realtime(priority: int) -> bool:
    """Run the calling thread under SCHED_FIFO at `priority` (Linux, needs CAP_SYS_NICE).

    Opt-in (`--rt-priority`): what a robot controller does on a real-time kernel. Returns
    False, with a warning, where the system does not allow it.
    """
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, PermissionError, OSError) as exc:
        log.info("real-time scheduling (SCHED_FIFO %d) not available: %s", priority, exc)
        return False
    return True


class FixedRateLoop:
    """Runs `body(cycle, deadline_ns)` every `period_ns` on `clock` until stopped."""

    def __init__(
        self,
        period_ns: int,
        clock: Clock | None = None,
        *,
        history: int = 1 << 16,
        freeze_gc: bool = True,
        switch_interval_s: float | None = 0.0002,
        realtime_priority: int | None = None,
    ) -> None:
        if period_ns <= 0:
            raise ValueError("period_ns must be positive")
        self.period_ns = int(period_ns)
        self.freeze_gc = freeze_gc
        self.switch_interval_s = switch_interval_s
        self.realtime_priority = realtime_priority
        self.realtime = False
        self.clock: Clock = clock if clock is not None else WallClock()
        self._stop = threading.Event()
        self._lateness = np.zeros(history, dtype=np.int64)
        self._intervals = np.zeros(history, dtype=np.int64)
        self.cycles = 0
        self.misses = 0
        self.skipped = 0
        self._phase_ns = 0

    def shift_phase(self, delta_ns: int) -> None:
        """Move every later deadline by `delta_ns` (a phase lock's correction; the rate
        stays drift-free: deadlines are still t0 + offset + k·period)."""
        self._phase_ns += int(delta_ns)

    def stop(self) -> None:
        self._stop.set()

    @property
    def stopped(self) -> bool:
        return self._stop.is_set()

    def run(
        self,
        body: Callable[[int, int], None],
        *,
        max_cycles: int | None = None,
        start_ns: int | None = None,
    ) -> LoopStatistics:
        if self.realtime_priority:
            self.realtime = make_thread_realtime(self.realtime_priority)
        if self.switch_interval_s is not None:
            # A busy Python thread holds the GIL for up to the switch interval (5 ms by
            # default) before the loop thread can run: five missed cycles at 1 kHz.
            sys.setswitchinterval(self.switch_interval_s)
        if self.freeze_gc:
            freeze_heap()  # what start-up allocated is never scanned mid-loop
        clock = self.clock
        period = self.period_ns
        t0 = clock.now_ns() + period if start_ns is None else start_ns
        k = 0
        last_start: int | None = None
        n = len(self._lateness)
        while not self._stop.is_set() and (max_cycles is None or self.cycles < max_cycles):
            deadline = t0 + self._phase_ns + k * period
            if not clock.sleep_until(deadline):
                break
            start = clock.now_ns()
            late = start - deadline
            if late > period:
                self.misses += 1
                behind = late // period
                if behind > 1:
                    # Too far behind: drop the cycles that can no longer start on time.
                    self.skipped += int(behind) - 1
                    k += int(behind) - 1
                    deadline = t0 + self._phase_ns + k * period
            i = self.cycles % n
            self._lateness[i] = late
            self._intervals[i] = (start - last_start) if last_start is not None else period
            last_start = start
            body(self.cycles, deadline)
            clock.cycle_done(deadline)
            self.cycles += 1
            k += 1
        return self.statistics()

    def link_statistics_fields(self) -> dict[str, float]:
        """The loop's figures as LinkStatistics fields (a site's `extra_statistics`).

        Jitter over the last 1000 cycles only: numpy holds the GIL for a whole percentile,
        and one over the full history would stall the loop thread for a millisecond.
        """
        n = len(self._lateness)
        count = min(self.cycles, 1000)
        end = self.cycles % n
        idx = np.arange(end - count, end) % n
        recent = self._lateness[idx]
        jitter = float(np.percentile(recent, 99)) / 1e3 if count else 0.0
        return {
            "loop_cycles": self.cycles,
            "loop_deadline_misses": self.misses + self.skipped,
            "loop_jitter_us_p99": jitter,
        }

    def statistics(self) -> LoopStatistics:
        count = min(self.cycles, len(self._lateness))
        if count == 0:
            return LoopStatistics(0, 0, 0, 0.0, 0.0, 0.0, 0.0)
        late = self._lateness[:count] / 1e3
        jitter = np.abs(self._intervals[:count] - self.period_ns) / 1e3
        return LoopStatistics(
            cycles=self.cycles,
            misses=self.misses,
            skipped=self.skipped,
            lateness_us_p50=float(np.percentile(late, 50)),
            lateness_us_p99=float(np.percentile(late, 99)),
            lateness_us_max=float(late.max()),
            period_jitter_us_p99=float(np.percentile(jitter, 99)),
        )
