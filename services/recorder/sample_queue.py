"""The bounded hand-off between Zenoh's delivery thread and the recorder's writer thread.

The callback side never blocks: when the queue is full the sample is dropped and counted
(`dropped`), and the deepest the queue has been is kept (`depth_max`), so an overloaded
recorder says so in its summary instead of stalling Zenoh or losing data silently.
"""

from __future__ import annotations

import queue
from typing import NamedTuple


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
        self._queue: queue.Queue[RawSample | None] = queue.Queue(maxsize)
        self.dropped = 0
        self.depth_max = 0

    def offer(self, item: RawSample) -> bool:
        """Enqueue without blocking; False (and counted) when full."""
        try:
            self._queue.put_nowait(item)
        except queue.Full:
            self.dropped += 1
            return False
        depth = self._queue.qsize()
        if depth > self.depth_max:
            self.depth_max = depth
        return True

    def get(self, timeout_s: float) -> RawSample | None:
        """Next sample, or None after `timeout_s` (or at the end marker)."""
        try:
            return self._queue.get(timeout=timeout_s)
        except queue.Empty:
            return None

    def get_nowait(self) -> RawSample | None:
        try:
            return self._queue.get_nowait()
        except queue.Empty:
            return None

    def depth(self) -> int:
        return self._queue.qsize()
