"""The sample of one simulated instant from a fast stream, for a slow lockstep consumer.

The ultrasound renders 25 frames per simulated second from the follower's 1 kHz state; on
the lockstep clock each frame must show the state of its own instant, though the follower may
already have published a lookahead further. A held subscription would do, but decoding 1000
states per simulated second cost that process more than its rendering. Here Zenoh keeps the
raw samples in its ring (no Python per sample), and `at(t)` decodes only the few a binary
search over them needs. The samples of one sender arrive in order, one per instant (a
batch's elements in turn).
"""

from __future__ import annotations

import time
from collections import deque
from typing import Generic, TypeVar

import zenoh

from schemas import Message, PayloadError
from schemas.batch import payloads_in
from schemas.fast_decoder import decode_received
from services.site.stream_counters import log_dropped

M = TypeVar("M", bound=Message)


class SimTimeRing(Generic[M]):
    """`at(t)`: the message whose `sim_time_ns` is t (waiting for it to arrive)."""

    def __init__(self, session: zenoh.Session, key: str, cls: type[M], capacity: int = 1024):
        self.key = key
        self.cls = cls
        self.invalid = 0
        self.missing = 0
        """Instants asked for that no sample had (the sender skipped or was replaced)."""
        self._raw: deque[bytes] = deque()
        self._subscriber = session.declare_subscriber(key, zenoh.handlers.RingChannel(capacity))

    def _pull(self) -> None:
        while (sample := self._subscriber.try_recv()) is not None:
            try:
                self._raw.extend(payloads_in(sample.payload.to_bytes()))
            except PayloadError as exc:
                self._count_invalid(exc)

    def _count_invalid(self, exc: PayloadError) -> None:
        self.invalid += 1
        log_dropped(self.key, exc, self.invalid)

    def _decoded(self, i: int) -> tuple[int, M | None]:
        """Simulated time and message of the i-th raw sample (-1, None: it does not decode
        or has no simulated time)."""
        try:
            message = decode_received(self._raw[i], self.cls)
        except PayloadError as exc:
            self._count_invalid(exc)
            return -1, None
        sim_time = getattr(message, "sim_time_ns", None)
        if sim_time is None:
            return -1, None
        return int(sim_time), message  # type: ignore[return-value]

    def at(self, t_ns: int, timeout_s: float = 30.0, stopped=lambda: False) -> M | None:
        """The message of simulated time `t_ns`; samples before it are dropped. None when
        none has that time (counted in `missing`), on timeout or once `stopped()`."""
        waited = time.monotonic()
        self._pull()
        while not self._raw or self._decoded(len(self._raw) - 1)[0] < t_ns:
            if stopped() or time.monotonic() - waited > timeout_s:
                return None
            time.sleep(0.0001)
            self._pull()
        lo, hi = 0, len(self._raw) - 1  # the newest is at or after t: search the first >= t
        while lo < hi:
            mid = (lo + hi) // 2
            if self._decoded(mid)[0] < t_ns:
                lo = mid + 1
            else:
                hi = mid
        for _ in range(lo):
            self._raw.popleft()
        sim_time, message = self._decoded(0)
        if sim_time != t_ns:
            self.missing += 1
            return None
        return message

    def undeclare(self) -> None:
        self._subscriber.undeclare()
