"""The phase lock moves a loop's phase until the remote wait sits at its target."""

from __future__ import annotations

import itertools
import time

from services.site.phase_lock import PhaseLock
from services.site.rate_loop import FixedRateLoop

PERIOD = 1_000_000


def _simulate(lock: PhaseLock, remote_phase_ns: int, leg_ns: int, cycles: int) -> list[int]:
    """Our sends at phase `shifted`, the remote cycle at `remote_phase_ns`: the wait is the
    time from arrival to the next remote cycle start."""
    waits = []
    for _ in range(cycles):
        lock.step()
        arrival = (lock.shifted_ns + leg_ns) % PERIOD
        wait = (remote_phase_ns - arrival) % PERIOD
        waits.append(wait)
        lock.observe(wait)
    return waits


def test_locks_from_any_starting_phase_to_the_target_wait() -> None:
    for remote in (0, 137_000, 500_000, 910_000):
        lock = PhaseLock(PERIOD, target_wait_ns=300_000)
        waits = _simulate(lock, remote, leg_ns=150_000, cycles=3000)
        assert abs(waits[-1] - 300_000) <= lock.deadband_ns, (remote, waits[-1])


def test_a_shift_is_spread_over_cycles_and_taken_the_short_way_round() -> None:
    lock = PhaseLock(PERIOD, target_wait_ns=300_000, window=10)
    for _ in range(10):
        lock.observe(900_000)  # 600 µs of wait too many: 400 µs earlier is the same phase
    shifts = [lock.step() for _ in range(20)]
    assert max(abs(x) for x in shifts) <= lock.max_step_ns
    assert sum(shifts) == -400_000 and lock.step() == 0
    # while the shift settles, waits that describe the old phase are ignored
    lock.observe(900_000)
    assert lock.waits_gathered == 0


def test_small_errors_are_left_alone() -> None:
    lock = PhaseLock(PERIOD, target_wait_ns=300_000, window=5)
    for wait in (320_000, 290_000, 330_000, 310_000, 300_000):
        lock.observe(wait)
    assert [lock.step() for _ in range(5)] == [0] * 5


def test_shift_phase_moves_the_loop_deadlines() -> None:
    loop = FixedRateLoop(PERIOD, freeze_gc=False, switch_interval_s=None)
    deadlines: list[int] = []

    def body(k: int, deadline: int) -> None:
        deadlines.append(deadline)
        if k == 4:
            loop.shift_phase(250_000)

    loop.run(body, max_cycles=10)
    steps = [b - a for a, b in itertools.pairwise(deadlines)]
    assert steps[4] == PERIOD + 250_000
    assert all(s == PERIOD for i, s in enumerate(steps) if i != 4)
    assert time.monotonic_ns() >= deadlines[-1]
