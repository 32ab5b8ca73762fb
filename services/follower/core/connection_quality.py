"""Connection quality of the leader's command stream, as KUKA FRI grades its remote side.

Four grades (excellent, good, fair, poor) plus "lost" (nothing for `lost_after_s`), from a
sliding window of command *arrivals on the follower's clock*: inter-arrival gaps (max, and
the jitter as their standard deviation), loss (missing sequence numbers) and the round-trip
time measured with the echo (follower send time echoed back, minus the leader's holding
time: both ends of the interval on the follower's clock). Sender time minus receiver time
is never used: the clocks are not synchronised.

Thresholds are relative to the configured delay and jitter of the link, so a delay study
with a steady but late stream (e.g. 200 ms each way) still grades "excellent": a constant
delay shifts the RTT, not the gaps. Statistics are updated incrementally, O(1) per
arrival, because this runs every millisecond.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

from schemas.follower_state import LinkQuality

LEVELS: tuple[LinkQuality, ...] = ("lost", "poor", "fair", "good", "excellent")
_RANK = {name: i for i, name in enumerate(LEVELS)}


def at_least(quality: LinkQuality, minimum: LinkQuality) -> bool:
    return _RANK[quality] >= _RANK[minimum]


@dataclass(frozen=True)
class ConnectionQualityConfig:
    nominal_period_s: float = 0.001
    configured_delay_s: float = 0.0
    """One-way delay the link is expected to have (a delay study's injected latency)."""
    configured_jitter_s: float = 0.0
    """Standard deviation of the injected delay."""
    window_s: float = 0.2
    min_samples: int = 20
    """Fewer arrivals in the window grade at most "fair": too little evidence to engage."""
    lost_after_s: float = 0.1


@dataclass(frozen=True)
class LevelThresholds:
    max_gap_s: float
    max_jitter_s: float
    max_loss: float
    max_rtt_s: float


def level_thresholds(config: ConnectionQualityConfig) -> dict[LinkQuality, LevelThresholds]:
    """Limits of excellent, good and fair (anything worse is poor)."""
    t, d, j = config.nominal_period_s, config.configured_delay_s, config.configured_jitter_s
    rtt = 2.0 * d
    return {
        "excellent": LevelThresholds(3 * t + 3 * j, 2e-4 + 1.5 * j, 0.005, rtt + 3 * j + 3e-3),
        "good": LevelThresholds(8e-3 + 4 * j, 1e-3 + 2 * j, 0.02, 1.2 * rtt + 4 * j + 15e-3),
        "fair": LevelThresholds(20e-3 + 5 * j, 3e-3 + 3 * j, 0.10, 1.5 * rtt + 5 * j + 50e-3),
    }


class LinkStatistics(NamedTuple):
    quality: LinkQuality
    samples: int
    max_gap_s: float
    jitter_s: float
    loss: float
    rtt_s: float | None


class ConnectionQualityMonitor:
    """Feed every in-order command arrival; ask for the grade once per cycle."""

    def __init__(self, config: ConnectionQualityConfig | None = None) -> None:
        self.config = config or ConnectionQualityConfig()
        self.thresholds = level_thresholds(self.config)
        self._window_ns = round(self.config.window_s * 1e9)
        self._lost_ns = round(self.config.lost_after_s * 1e9)
        self.reset()

    def reset(self) -> None:
        """Forget the stream (new sender epoch): quality must be earned again."""
        self._arrivals: deque[tuple[int, int, int]] = deque()  # (t, gap, seq)
        self._max_gaps: deque[tuple[int, int]] = deque()  # decreasing gaps (t, gap)
        self._rtts: deque[tuple[int, int]] = deque()
        self._gap_sum = 0
        self._gap_sq_sum = 0
        self._rtt_sum = 0
        self._last_ns: int | None = None

    def on_command(
        self,
        receive_ns: int,
        seq: int,
        echo_send_time_ns: int = 0,
        echo_age_ns: int = 0,
    ) -> None:
        """One accepted arrival. `echo_*`: the leader's echo of our last FollowerState
        (0 when it has none yet): RTT = receive − echo_send_time − echo_age."""
        if self._last_ns is not None:
            gap = receive_ns - self._last_ns
            self._arrivals.append((receive_ns, gap, seq))
            self._gap_sum += gap
            self._gap_sq_sum += gap * gap
            while self._max_gaps and self._max_gaps[-1][1] <= gap:
                self._max_gaps.pop()
            self._max_gaps.append((receive_ns, gap))
        else:
            self._arrivals.append((receive_ns, 0, seq))
        self._last_ns = receive_ns
        if echo_send_time_ns > 0:
            rtt = receive_ns - echo_send_time_ns - echo_age_ns
            if rtt >= 0:
                self._rtts.append((receive_ns, rtt))
                self._rtt_sum += rtt
        self._expire(receive_ns)

    def _expire(self, now_ns: int) -> None:
        horizon = now_ns - self._window_ns
        arrivals = self._arrivals
        while arrivals and arrivals[0][0] < horizon:
            _, gap, _ = arrivals.popleft()
            self._gap_sum -= gap
            self._gap_sq_sum -= gap * gap
        while self._max_gaps and self._max_gaps[0][0] < horizon:
            self._max_gaps.popleft()
        while self._rtts and self._rtts[0][0] < horizon:
            self._rtt_sum -= self._rtts.popleft()[1]

    @property
    def rtt_samples(self) -> int:
        """Round trips in the window as of the last `statistics` (echoes of our epoch)."""
        return len(self._rtts)

    def statistics(self, now_ns: int) -> LinkStatistics:
        self._expire(now_ns)
        n = len(self._arrivals)
        if self._last_ns is None or n == 0 or now_ns - self._last_ns > self._lost_ns:
            return LinkStatistics("lost", n, math.inf, 0.0, 1.0, None)
        gaps = n - 1 if self._arrivals[0][1] == 0 else n
        max_gap_ns = max(self._max_gaps[0][1] if self._max_gaps else 0, now_ns - self._last_ns)
        if gaps > 0:
            mean = self._gap_sum / gaps
            jitter = math.sqrt(max(self._gap_sq_sum / gaps - mean * mean, 0.0)) * 1e-9
        else:
            jitter = 0.0
        span = self._arrivals[-1][2] - self._arrivals[0][2] + 1
        loss = max(0.0, 1.0 - n / span) if span > 0 else 0.0
        rtt = self._rtt_sum / len(self._rtts) * 1e-9 if self._rtts else None
        quality = self._grade(n, max_gap_ns * 1e-9, jitter, loss, rtt)
        return LinkStatistics(quality, n, max_gap_ns * 1e-9, jitter, loss, rtt)

    def quality(self, now_ns: int) -> LinkQuality:
        return self.statistics(now_ns).quality

    def _grade(
        self, n: int, max_gap: float, jitter: float, loss: float, rtt: float | None
    ) -> LinkQuality:
        for level in ("excellent", "good", "fair"):
            lim = self.thresholds[level]
            if level != "fair" and n < self.config.min_samples:
                continue
            if level == "excellent" and rtt is None:
                continue  # no RTT evidence yet: at most good
            if (
                max_gap <= lim.max_gap_s
                and jitter <= lim.max_jitter_s
                and loss <= lim.max_loss
                and (rtt is None or rtt <= lim.max_rtt_s)
            ):
                return level
        return "poor"
