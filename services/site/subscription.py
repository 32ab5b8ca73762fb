"""A validating subscriber: every payload decoded, validated, sequence-checked and counted.

A payload that fails validation is counted by its reason and dropped with a log line; it
never reaches a handler. With a handler, each accepted message is passed to it on Zenoh's
delivery thread (keep it short); without one, messages queue for `drain`/`latest`.

The common case, a 1 kHz sample that the network model passes unchanged, takes the path in
fast_path.SampleReceiver. Everything else is here: lockstep batches (taken apart message by
message) and holds (a simulated-time message handled at its simulated due time), samples the
injected network model delays or drops, deferred decoding, and payloads the fast decoder
refuses (pydantic decides and explains them).
"""

from __future__ import annotations

import logging
import time
from collections import deque
from collections.abc import Callable
from functools import partial
from typing import Any, Generic, TypeVar

from schemas import Message, PayloadError, StreamMessage, decode, expected_schema
from schemas.batch import unpack_batch
from schemas.fast_decoder import decode_received, fast_decoder
from services.site.fast_path import SampleReceiver
from services.site.received import Received
from services.site.sim_time_hold import SimTimeHold
from services.site.site_edge import SiteEdge
from services.site.stream_counters import StreamCounters

log = logging.getLogger("pleura.site")

M = TypeVar("M", bound=Message)


class Subscription(SampleReceiver, Generic[M]):
    """Validating subscriber of one key expression (`Site.subscribe`).

    `deferred`: the delivery thread only notes the payload and its arrival time; decoding,
    validation and the handler run on the thread that calls `poll`/`drain`/`latest` (a
    1 kHz loop, once per cycle). A hot stream then never makes a second Python thread take
    the GIL in the middle of the loop's cycle: at a 0.2 ms switch interval that handover
    stretched cycles past the period whenever both cores were busy."""

    def __init__(
        self,
        site: SiteEdge,
        key: str,
        cls: type[M] | None,
        handler: Callable[[Received[M]], None] | None,
        maxlen: int,
        deferred: bool = False,
    ) -> None:
        self.site = site
        self.key = key
        self.cls = cls
        self.handler = handler
        # Lockstep waits for a sample to be delivered before it lets the loop run, so there
        # the loop cannot be the one to decode it: deferral is for real time only.
        realtime = site.clock.name != "lockstep"
        self.deferred = deferred and realtime
        self.counters: dict[str, StreamCounters] = {}
        self._queue: deque[Received[M]] = deque(maxlen=maxlen)
        self._arrived: deque[tuple[str, int, bytes]] = deque(maxlen=maxlen)
        self._latest: Received[M] | None = None
        self.overflowed = 0
        """Messages (or deferred samples) that a full queue pushed out, unread."""
        self.handler_errors = 0
        self.closed = False
        self._fixed_key = key if not any(c in key for c in "*$") else None
        self._fixed_counters: StreamCounters | None = None
        if self._fixed_key is not None:
            # known as subscribed before its first sample (lockstep waits)
            self._fixed_counters = self._counters(key)
        fast = fast_decoder(cls) if cls is not None else None
        self._decode_fast = fast.decode_fast if fast is not None else None
        self._decode: Callable[[bytes], Any] | None = None
        """A known schema's decoder: its twin's (msgspec, then pydantic), or pydantic's."""
        if cls is not None:
            self._decode = fast.decode if fast is not None else partial(decode, expected=cls)
        self._decode_refused = fast.decode_refused if fast is not None else self._decode
        """What decodes a payload the fast path's msgspec already refused (not twice)."""
        self._straight = realtime and not self.deferred
        """Samples go from the Zenoh callback straight to decoding (unless the network
        model holds them): on the real-time clock, not deferred."""
        self._stream = cls is not None and issubclass(cls, StreamMessage)
        self._subscriber = site.session.declare_subscriber(key, self._on_sample)

    @property
    def queued(self) -> int:
        """Messages waiting for `drain` (a subscription without a handler)."""
        return len(self._queue)

    @property
    def unpolled(self) -> int:
        """Deferred samples that arrived and wait for `poll` to decode them."""
        return len(self._arrived)

    def peek(self) -> list[Received[M]]:
        """The queued messages, oldest first, left in the queue for `drain`."""
        return list(self._queue)

    def drain(self) -> list[Received[M]]:
        """Every queued message since the last drain, oldest first."""
        if self.deferred:
            self.poll()
        out = []
        queue = self._queue
        while queue:
            out.append(queue.popleft())
        return out

    def latest(self) -> Received[M] | None:
        """The newest message handed on (queued or handled), if any."""
        if self.deferred:
            self.poll()
        return self._latest

    def poll(self) -> None:
        """Decode and hand on the deferred samples that arrived, on the calling thread."""
        arrived = self._arrived
        while arrived:
            key, recv_ns, payload = arrived.popleft()
            self._accept(key, recv_ns, payload)

    def undeclare(self) -> None:
        self._subscriber.undeclare()

    # -- what leaves the 1 kHz path (fast_path.SampleReceiver) -----------------------------
    def _take_batch(self, key: str, arrival: int, payload: bytes) -> None:
        try:
            payloads = unpack_batch(payload)
        except PayloadError as exc:
            self._counters(key).count_invalid(exc)
            return
        for element in payloads:  # a lockstep site's hand-off: each as if it came alone
            self._take(key, arrival, element)

    def _take(self, key: str, arrival: int, payload: bytes) -> None:
        site = self.site
        if site.sim_hold is None and not site.injector.unmodelled(key, "in"):
            # delayed or dropped by the network model: received when it releases it
            take = self._note if self.deferred else self._accept
            site.injector.route(key, "in", lambda: take(key, time.monotonic_ns(), payload), arrival)
        elif self.deferred:
            self._note(key, arrival, payload)
        else:  # (on the lockstep clock the network model acts in simulated time: `_accept`)
            self._accept(key, arrival, payload)

    def _note(self, key: str, recv_ns: int, payload: bytes) -> None:
        """Deferred: keep the sample for `poll` (when full, the oldest goes, counted)."""
        arrived = self._arrived
        if len(arrived) == arrived.maxlen:
            self.overflowed += 1
        arrived.append((key, recv_ns, payload))

    def _accept(self, key: str, recv_ns: int, payload: bytes, refused: bool = False) -> None:
        """Decode (the fast decoder first, pydantic for what it refuses: at once when the
        fast path's msgspec has `refused` it already), then `_deliver`."""
        if self.closed:
            return
        expected = None if self._decode is not None else expected_schema(key)
        try:
            if self._decode is not None:
                decode = self._decode_refused if refused else self._decode
                message: Any = decode(payload)
            else:  # a key expression: the schema its key carries, or any
                message = decode_received(payload, expected)
        except PayloadError as exc:
            self._counters(key).count_invalid(exc)
            return
        if self.cls is not None:
            stream = self._stream
        elif expected is not None:
            stream = issubclass(expected, StreamMessage)
        else:  # any schema: pydantic's message
            stream = isinstance(message, StreamMessage)
        if stream:
            self._deliver(key, recv_ns, message, message.epoch, message.seq)
        else:
            self._deliver(key, recv_ns, message, None, 0)

    def _counters(self, key: str) -> StreamCounters:
        counters = self.counters.get(key)
        if counters is None:
            counters = self.counters[key] = StreamCounters(key)
            self.site.received_streams.add(counters)
        return counters

    def _hold_until_due(self, received: Received[M], hold: SimTimeHold) -> None:
        """Lockstep: handled at its simulated due time, by the clock, on the loop thread."""
        message: Any = received.message
        key = received.key
        sim_time = getattr(message, "sim_time_ns", None)
        if sim_time is None:
            self._hand_on(received)
            return
        due = self.site.injector.sim_release(key, "in", sim_time)
        if due is None:
            hold.dropped += 1
            return
        due += hold.lag_ns(message.epoch)
        received.recv_ns = due  # received, in simulated time, when it is due
        hold.hold(due, sim_time, key, message.seq, lambda: self._hand_on(received))

    def _hand_on(self, received: Received[M]) -> None:
        if self.closed:
            return
        self._latest = received
        if self.handler is not None:
            try:
                self.handler(received)
            except Exception:  # a handler bug must not kill the delivery thread
                self._handler_failed(received)
        else:
            if len(self._queue) == self._queue.maxlen:
                self.overflowed += 1
            self._queue.append(received)

    def _handler_failed(self, received: Received[M]) -> None:
        self.handler_errors += 1
        if self.handler_errors <= 3 or self.handler_errors % 1000 == 0:
            log.exception("handler for %s failed (#%d)", received.key, self.handler_errors)
