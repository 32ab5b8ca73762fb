"""The fixed-rate loop keeps absolute deadlines, counts misses and runs on either clock."""

from __future__ import annotations

import itertools
import threading
import time

from pleura_testing import wait_for

from services.site.clock import LockstepClock, WallClock
from services.site.rate_loop import FixedRateLoop


def test_wall_clock_rate_does_not_drift() -> None:
    loop = FixedRateLoop(2_000_000, WallClock())  # 500 Hz
    starts: list[int] = []
    t0 = time.monotonic_ns()
    stats = loop.run(lambda k, d: starts.append(d), max_cycles=250)
    elapsed = time.monotonic_ns() - t0
    # Deadlines are exactly t0 + k·period: no accumulation of sleep overshoot. A stall of the
    # machine longer than two periods makes the loop skip cycles, on the same grid.
    steps = [b - a for a, b in itertools.pairwise(starts)]
    assert all(step > 0 and step % 2_000_000 == 0 for step in steps)
    assert sum(step // 2_000_000 - 1 for step in steps) == stats.skipped
    assert 0.49e9 < elapsed - stats.skipped * 2_000_000 < 0.56e9
    assert stats.cycles == 250


def test_a_late_cycle_is_a_miss_and_the_loop_skips_instead_of_bursting() -> None:
    loop = FixedRateLoop(1_000_000, WallClock())
    deadlines: list[int] = []

    def body(k: int, deadline: int) -> None:
        deadlines.append(deadline)
        if k == 20:
            time.sleep(0.0055)  # the stimulus: this cycle's body overruns by 5.5 periods

    stats = loop.run(body, max_cycles=60)
    assert stats.misses >= 1
    assert stats.skipped >= 3
    gaps = [b - a for a, b in itertools.pairwise(deadlines)]
    assert max(gaps) >= 4_000_000  # skipped over the stall rather than running back to back
    assert stats.miss_pct > 0
    assert stats.lateness_us_max > 1000


def test_sleeping_loop_does_not_burn_a_core() -> None:
    loop = FixedRateLoop(1_000_000, WallClock())
    cpu0 = time.process_time()
    loop.run(lambda k, d: None, max_cycles=500)
    cpu = time.process_time() - cpu0
    assert cpu < 0.35  # a busy-waiting loop would use ~0.5 s of CPU in 0.5 s


def test_lockstep_clock_runs_exactly_the_ticks_it_is_given() -> None:
    clock = LockstepClock()
    loop = FixedRateLoop(1_000_000, clock)
    seen: list[int] = []
    done: list[int] = []
    clock.on_cycle_done.append(done.append)
    runner = threading.Thread(target=lambda: loop.run(lambda k, d: seen.append(clock.now_ns())))
    runner.start()
    for k in range(1, 101):
        clock.advance_to(k * 1_000_000)
        wait_for(lambda k=k: len(done) >= k, 2.0, 0.0001)
    clock.stop()
    runner.join(2)
    assert seen == [k * 1_000_000 for k in range(1, 101)]
    assert done == seen
    assert loop.statistics().misses == 0


def test_lockstep_runs_faster_than_real_time() -> None:
    clock = LockstepClock()
    loop = FixedRateLoop(1_000_000, clock)

    def driver() -> None:
        t = 0
        while not loop.stopped and t < 2_000_000_000:
            t += 1_000_000
            clock.advance_to(t)
            time.sleep(0)  # (not a wait: lets the loop's thread take the GIL)

    t0 = time.monotonic()
    threading.Thread(target=driver, daemon=True).start()
    loop.run(lambda k, d: None, max_cycles=1000)  # one simulated second
    assert time.monotonic() - t0 < 1.0
