"""The bounded hand-off between Zenoh's delivery thread and the recorder's writer thread.

The callback side never blocks: when the queue is full the sample is dropped and counted
(`dropped`), and the deepest the queue has been is kept (`depth_max`), so an overloaded
recorder says so in its summary instead of stalling Zenoh or losing data silently.

A deque (its append and popleft are atomic) that the writer polls every couple of
milliseconds, not a `queue.Queue`: at several thousand samples a second, the Queue's
Python-level locking and the wake-up of the writer for every sample (a context switch and a
GIL hand-over each) were most of the recorder's CPU. Arrival times are taken in the
callback, so polling delays the writing, never the timestamps.
"""

from __future__ import annotations

import time
from collections import deque
from typing import NamedTuple

_POLL_S = 0.002
"""How long the writer sleeps when it finds the queue empty."""


class RawSample(NamedTuple):
    key: str
    encoding: str
    payload: bytes
    recv_ns: int
    """Monotonic receive time, taken first thing in the callback."""
    record: bool
    """False for samples subscribed only to keep the run's metadata up to date."""


class SampleQueue:
    def __init__(self, maxsize: int) -> None:
        if maxsize <= 0:
            raise ValueError("queue size must be positive")
        self.maxsize = maxsize
        self._items: deque[RawSample] = deque()
        self.dropped = 0
        self.depth_max = 0

    def offer(self, item: RawSample) -> bool:
        """Enqueue without blocking; False (and counted) when full."""
        items = self._items
        depth = len(items)
        if depth >= self.maxsize:
            self.dropped += 1
            return False
        items.append(item)
        if depth >= self.depth_max:
            self.depth_max = depth + 1
        return True

    def get(self, timeout_s: float) -> RawSample | None:
        """Next sample, or None when none came within `timeout_s` (polled)."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                return self._items.popleft()
            except IndexError:
                pass
            left = deadline - time.monotonic()
            if left <= 0.0:
                return None
            time.sleep(min(left, _POLL_S))

    def get_nowait(self) -> RawSample | None:
        try:
            return self._items.popleft()
        except IndexError:
            return None

    def depth(self) -> int:
        return len(self._items)
