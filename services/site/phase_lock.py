"""Phase lock: a loop times its sends to arrive just before the remote cycle that uses them.

Two 1 kHz loops on independent clocks meet at a random phase: a leader command waits at the
follower anywhere between 0 and one period (1 ms) for the cycle that consumes it, fixed for
a whole run, so the round trip and the reference's age at the controller are up to a period
worse than they need be. The follower reports that wait per command (`echo_age_ns` of
FollowerState: its cycle start minus the command's arrival, on the follower's own clock, so
no clock sync is needed). The leader shifts its own loop's phase until the median wait sits
at `target_wait_ns`: late enough to be fresh, early enough that the network's jitter does
not push a command past the cycle start (which costs a whole period). Clock drift between
machines is tracked the same way. Pure arithmetic; the site feeds it and applies the shift.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class PhaseLock:
    period_ns: int
    target_wait_ns: int = 300_000
    """Median wait aimed at: about three times the loopback leg's p99 jitter."""
    window: int = 250
    """Waits per estimate (a quarter of a second at 1 kHz)."""
    deadband_ns: int = 60_000
    """Errors smaller than this are left alone (the median's own noise)."""
    max_step_ns: int = 20_000
    """Largest phase change per cycle: a shift spreads over cycles (2 % of a period each),
    so the device's sampling never stutters."""
    settle_cycles: int = 20
    """Cycles after a shift whose waits still describe the old phase (in flight)."""
    _waits: list[int] = field(default_factory=list)
    _pending_ns: int = 0
    _settling: int = 0
    shifted_ns: int = 0
    """Total shift applied so far (positive: the loop runs later)."""

    @property
    def waits_gathered(self) -> int:
        """Waits gathered toward the next estimate (none while a shift is applied or
        settles: those describe the old phase)."""
        return len(self._waits)

    def observe(self, wait_ns: int) -> None:
        """One follower-side wait of one of our commands."""
        if self._pending_ns or self._settling:
            return
        if 0 <= wait_ns < 4 * self.period_ns:
            self._waits.append(int(wait_ns))
        if len(self._waits) >= self.window:
            waits = sorted(self._waits)
            self._waits.clear()
            error = waits[len(waits) // 2] - self.target_wait_ns
            if abs(error) > self.deadband_ns:
                # A later send waits less; a wait above one period means the command missed
                # cycles, and any shift is taken modulo the period.
                self._pending_ns = error % self.period_ns
                if self._pending_ns > self.period_ns // 2:
                    self._pending_ns -= self.period_ns

    def step(self) -> int:
        """The phase change (ns) to apply before this cycle's deadline; usually 0."""
        if self._settling:
            self._settling -= 1
            return 0
        pending = self._pending_ns
        if not pending:
            return 0
        shift = max(-self.max_step_ns, min(self.max_step_ns, pending))
        self._pending_ns -= shift
        self.shifted_ns += shift
        if not self._pending_ns:
            self._settling = self.settle_cycles
        return shift
