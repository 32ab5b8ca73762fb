"""The 1 kHz path: a wire map from `Publisher.send_fields` to a handler at the other site.

A leader command takes this path, and so does the follower's state that answers it:

    sender:   `MapSender.send_fields(map)`: stamp (epoch, seq, send time), schema tag, pack
              (ormsgpack), Zenoh `put`
    receiver: `SampleReceiver._on_sample`: payload -> twin (schemas.fast_decoder: msgspec
              decodes and validates in C) -> `_deliver`: sequence check, counters -> handler

Why it is one module, written the way it is: between two 1 kHz samples the caches go cold,
and then each Python call costs 1–3 µs, a large part of what the transport adds to Zenoh's
own round trip (`pleura bench wire`). So this path calls as little as it can: the stamping,
the common case of the sequence check and the common case of the network model (a key that
passes unchanged) are written inline here, once, and everything else leaves the path at its
first branch: models and bulk arrays (validated before sending), lockstep batches and holds,
delayed or dropped samples, deferred subscriptions, payloads msgspec refuses (pydantic
decides and explains them). Those live with `Publisher` (publisher.py) and `Subscription`
(subscription.py), of which the two classes here are the 1 kHz halves.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any

import zenoh

from schemas.base import SCHEMA_FIELD, VERSION_FIELD
from schemas.batch import BATCH_FIRST_BYTES
from schemas.codec import encode, pack_fields
from schemas.fast_decoder import FAST_REFUSED
from schemas.wire_map import REQUIRED
from services.site.received import Received
from services.site.sequence_tracker import IN_ORDER
from services.site.site_edge import SiteEdge
from services.site.stream_counters import StreamCounters


class MapSender(ABC):
    """`Publisher`'s wire-map half: `fields()` and `send_fields()` (attributes set by
    Publisher.__init__)."""

    site: SiteEdge
    key: str
    cls: type[Any]
    seq: int
    _stream: bool
    _validates: bool
    _bulk: bool
    _pack: Callable[[dict[str, Any]], bytes]
    _blank: dict[str, Any]
    _factories: tuple[tuple[str, Callable[[], Any]], ...]
    _schema_name: str
    _schema_version: str
    _publisher: zenoh.Publisher
    _batch: Any

    def fields(self) -> dict[str, Any]:
        """A new wire map to fill in and pass to `send_fields`: every field of the schema in
        order, defaults set, the required ones (stamps aside) still to set. A filled map may
        be kept as a template and copied (`dict.copy`) for each message."""
        fields = self._blank.copy()
        for name, factory in self._factories:
            fields[name] = factory()
        return fields

    def send_fields(self, fields: dict[str, Any], *, validate: bool | None = None) -> Any:
        """The send path for wire maps (the 1 kHz streams): stamp the map in place (a sender
        may read its stamps back), pack it as it is and send it; it becomes the payload: do
        not reuse it. A map with every field in place costs about half what keywords do,
        cold: no dict is built for the call, and the stamps and the tag overwrite keys it
        already has (no resize).

        Receivers validate every payload. `validate` builds and validates the model first
        and returns it (a refused map raises and spends no seq number); by default only with
        PLEURA_VALIDATE_SEND=1 (the tests set it, to catch a sender's bug where it is made)
        and always for schemas with bulk arrays, which the model lays out."""
        site = self.site
        if self._stream:
            self.seq += 1
            fields["epoch"] = site.epoch
            fields["seq"] = self.seq
            # On a lockstep clock every time a site reports is simulated (RTTs included).
            fields["send_time_ns"] = (
                time.monotonic_ns() if site.sim_hold is None else site.clock.now_ns()
            )
        # (bulk arrays are laid out by the model: such a map is always built)
        if self._bulk or (self._validates if validate is None else validate):
            message = self._validated(fields)
            payload = encode(message)
        else:
            message = None
            fields[SCHEMA_FIELD] = self._schema_name
            fields[VERSION_FIELD] = self._schema_version
            try:
                payload = self._pack(fields)
            except TypeError:
                payload = self._pack_refused(fields)
        if self._batch is None and site.injector.routes["out"].get(self.key, False) is None:
            self._publisher.put(payload)  # unmodelled and not lockstep: the common case
        else:
            self._put_modelled(payload)
        return message

    def _pack_refused(self, fields: dict[str, Any]) -> bytes:
        """A map the plain packer refused: a required field left unset is the sender's
        error; a numpy value makes this stream pack with numpy support from now on."""
        missing = [name for name, value in fields.items() if value is REQUIRED]
        if missing:
            self._unstamp()
            raise ValueError(f"{self.cls.__name__} on {self.key}: {', '.join(missing)} not set")
        self._pack = pack_fields
        return pack_fields(fields)

    def _unstamp(self) -> None:
        """Take back the seq number of a message refused before it was sent, so that
        receivers see no gap."""
        if self._stream:
            self.seq -= 1

    # Publisher's: the model path and what the network model or a lockstep batch takes.
    @abstractmethod
    def _validated(self, fields: dict[str, Any]) -> Any: ...

    @abstractmethod
    def _put_modelled(self, payload: bytes) -> None: ...


class SampleReceiver(ABC):
    """`Subscription`'s 1 kHz half: the Zenoh callback and the delivery of a decoded
    message (attributes set by Subscription.__init__)."""

    site: SiteEdge
    key: str
    handler: Callable[[Any], None] | None
    closed: bool
    _fixed_key: str | None
    _fixed_counters: StreamCounters | None
    _straight: bool
    _decode_fast: Callable[[bytes], Any] | None
    _stream: bool
    _latest: Any

    def _on_sample(self, sample: zenoh.Sample) -> None:
        arrival = time.monotonic_ns()
        key = self._fixed_key or str(sample.key_expr)
        payload = sample.payload.to_bytes()
        if payload and payload[0] in BATCH_FIRST_BYTES:
            self._take_batch(key, arrival, payload)
        elif not self._straight or self.site.injector.routes["in"].get(key, False) is not None:
            self._take(key, arrival, payload)  # delayed, deferred or lockstep
        elif (decode := self._decode_fast) is None or self.closed:
            self._accept(key, arrival, payload)
        else:
            try:
                message = decode(payload)
            except FAST_REFUSED:  # pydantic decides, and explains
                self._accept(key, arrival, payload, refused=True)
                return
            if self._stream:
                self._deliver(key, arrival, message, message.epoch, message.seq)
            else:
                self._deliver(key, arrival, message, None, 0)

    def _deliver(self, key: str, recv_ns: int, message: Any, epoch: int | None, seq: int) -> None:
        """Check the sequence (of a stream message: `epoch` not None), count and hand on
        one decoded message."""
        counters = self._fixed_counters or self._counters(key)
        verdict = IN_ORDER
        if epoch is not None:
            sequence = counters.sequence
            last_seq = sequence.last_by_epoch.get(epoch)
            # `SequenceTracker.check`'s common case, inline:
            if last_seq is not None and seq == last_seq + 1:
                sequence.last_by_epoch[epoch] = seq
                sequence.received += 1
            else:
                verdict = sequence.check(epoch, seq)
                if not verdict.accepted:
                    return
        previous_recv = counters.last_recv_ns
        if previous_recv and recv_ns - previous_recv > counters.gap_ns_max:
            counters.gap_ns_max = recv_ns - previous_recv
        counters.last_recv_ns = recv_ns
        counters.window_received += 1
        received = Received(message, key, recv_ns, verdict)
        hold = self.site.sim_hold
        if hold is not None and message.SIM_TIMED:
            self._hold_until_due(received, hold)
        elif self.handler is not None:  # `_hand_on`, inline
            # The sample it replaces is freed when this returns, after the handler (whose
            # reply is what a round trip waits on), not before: its objects are cold.
            replaced = self._latest  # noqa: F841
            self._latest = received
            try:
                self.handler(received)
            except Exception:  # a handler bug must not kill the delivery thread
                self._handler_failed(received)
        else:
            self._hand_on(received)
        if epoch is not None:  # after the hold took it: a lockstep clock waiting on this may go on
            delivered = counters.delivered
            if seq > delivered.get(epoch, 0):
                delivered[epoch] = seq

    # Subscription's: what leaves the 1 kHz path.
    @abstractmethod
    def _take_batch(self, key: str, arrival: int, payload: bytes) -> None: ...

    @abstractmethod
    def _take(self, key: str, arrival: int, payload: bytes) -> None: ...

    @abstractmethod
    def _accept(self, key: str, recv_ns: int, payload: bytes, refused: bool = False) -> None: ...

    @abstractmethod
    def _counters(self, key: str) -> StreamCounters: ...

    @abstractmethod
    def _hold_until_due(self, received: Any, hold: Any) -> None: ...

    @abstractmethod
    def _hand_on(self, received: Any) -> None: ...

    @abstractmethod
    def _handler_failed(self, received: Any) -> None: ...
