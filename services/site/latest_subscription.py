"""Only the newest sample of a fast stream, for a consumer much slower than it.

The ultrasound's 25 Hz against the follower's 1 kHz state, the GUI's redraw against every
stream: Zenoh keeps one sample in its ring, nothing runs in Python per sample, and a sample
is decoded only when `latest` is asked. It bypasses the injected network model and the
per-key counters: use it for a consumer on the sender's own site, never for a control stream.
"""

from __future__ import annotations

import time
from typing import Generic, TypeVar

import zenoh

from schemas import Message, PayloadError
from schemas.batch import payloads_in
from schemas.fast_decoder import decode_received
from services.site.received import Received
from services.site.sequence_tracker import SeqVerdict
from services.site.stream_counters import log_dropped

M = TypeVar("M", bound=Message)


class LatestSubscription(Generic[M]):
    """The newest valid message of one key (`Site.subscribe_latest`)."""

    def __init__(self, session: zenoh.Session, key: str, cls: type[M]) -> None:
        self.key = key
        self.cls = cls
        self.invalid = 0
        self._latest: Received[M] | None = None
        self._subscriber = session.declare_subscriber(key, zenoh.handlers.RingChannel(1))

    def latest(self) -> Received[M] | None:
        """The newest valid message; its `recv_ns` is when this call first saw it."""
        sample = self._subscriber.try_recv()
        if sample is not None:
            try:
                payload = payloads_in(sample.payload.to_bytes())[-1]
                message = decode_received(payload, self.cls)
            except PayloadError as exc:
                self.invalid += 1
                log_dropped(self.key, exc, self.invalid)
            else:
                self._latest = Received(message, self.key, time.monotonic_ns(), SeqVerdict.IN_ORDER)
        return self._latest

    def undeclare(self) -> None:
        self._subscriber.undeclare()
