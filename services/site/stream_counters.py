"""What a site counts of every key it receives: for LinkStatistics and for lockstep waits.

Each subscription keeps one `StreamCounters` per key (sequence verdicts, payloads dropped by
reason, rate, largest gap, the highest seq delivered per sender); the site's
`ReceivedStreams` holds them all, so that the statistics thread can report them and a
lockstep clock can wait until a sample it was announced has been delivered.
"""

from __future__ import annotations

import logging
from collections import Counter

from schemas import PayloadError, StreamStatistics
from services.site.sequence_tracker import SequenceTracker

log = logging.getLogger("pleura.site")

_LOG_FIRST = 5


def log_dropped(key: str, exc: PayloadError, count: int) -> None:
    """The log line of a payload dropped as invalid: the first few of a reason, then every
    thousandth (a flood of bad payloads must not flood the log)."""
    if count <= _LOG_FIRST or count % 1000 == 0:
        log.warning("dropped payload on %s (%s, #%d): %s", key, exc.reason, count, exc)


class StreamCounters:
    """Receive-side counters of one key, reported in LinkStatistics."""

    # Slots: the receive path reads and writes these for every sample, cold (as
    # SequenceTracker's).
    __slots__ = ("delivered", "gap_ns_max", "invalid", "key", "last_recv_ns", "sequence",
                 "window_received")  # fmt: skip

    def __init__(self, key: str) -> None:
        self.key = key
        self.sequence = SequenceTracker()
        self.invalid: Counter[str] = Counter()
        self.window_received = 0
        self.last_recv_ns = 0
        self.gap_ns_max = 0
        # Highest seq per sender epoch whose message is already in the queue or handled:
        # what a lockstep clock may rely on (the tracker moves before the message lands).
        self.delivered: dict[int, int] = {}

    def count_invalid(self, exc: PayloadError) -> None:
        """A payload dropped as invalid, counted by its reason and logged."""
        self.invalid[exc.reason] += 1
        log_dropped(self.key, exc, self.invalid[exc.reason])

    def snapshot(self, window_s: float) -> StreamStatistics:
        """The figures of the window now ending (its rate and largest gap restart)."""
        seq = self.sequence
        stats = StreamStatistics(
            key=self.key,
            received=seq.received,
            invalid=sum(self.invalid.values()),
            lost=seq.lost,
            reordered=seq.reordered,
            duplicates=seq.duplicates,
            new_epochs=seq.new_epochs,
            rate_hz=self.window_received / window_s if window_s > 0 else 0.0,
            gap_ms_max=self.gap_ns_max / 1e6,
        )
        self.window_received = 0
        self.gap_ns_max = 0
        return stats


class ReceivedStreams:
    """Every StreamCounters of a site's subscriptions, by key."""

    def __init__(self) -> None:
        self._all: list[StreamCounters] = []
        self._by_key: dict[str, list[StreamCounters]] = {}

    def add(self, counters: StreamCounters) -> None:
        self._all.append(counters)
        self._by_key.setdefault(counters.key, []).append(counters)

    def counters(self, key: str) -> list[StreamCounters]:
        """The counters of `key`, one per subscription that received it."""
        return list(self._by_key.get(key, ()))

    def snapshot(self, window_s: float) -> list[StreamStatistics]:
        return [c.snapshot(window_s) for c in list(self._all)]

    def delivered_seq(self, key: str, epoch: int) -> int | None:
        """Highest sequence number from sender `epoch` delivered on `key` (None: no
        subscription to it). Delivered means queued for `drain` or handled."""
        found = self._by_key.get(key)
        if not found:
            return None
        return max(c.delivered.get(epoch, 0) for c in found)
