"""A site: one Zenoh session with typed publishers and validating subscribers.

This is the thin edge every service stands on. Publishing stamps sender epoch, sequence
number and monotonic send time, validates and encodes; receiving decodes, validates, checks
the sequence and counts every dropped payload with its reason, so a bad payload never reaches
a controller and never stops the site. Both directions pass through the site's injected
network model. On the lockstep clock a site's 1 kHz streams leave once per hand-off, as one
batch sample each (schemas.batch), which receivers take apart message by message. Every
site holds a liveliness token, answers a `latest` query for its settings and publishes link
statistics once a second.
"""

from __future__ import annotations

import logging
import os
import random
import threading
import time
from collections import Counter, deque
from collections.abc import Callable
from typing import Any, Generic, TypeVar

import msgspec
import zenoh

from schemas import (
    ExamEvent,
    LinkStatistics,
    Message,
    NetworkSettings,
    PayloadError,
    SessionKeys,
    SiteSettings,
    StreamMessage,
    StreamStatistics,
    decode,
    encode,
    encoding_for,
    expected_schema,
)
from schemas.batch import (
    BATCH_FIRST_BYTES,
    batch_encoding,
    pack_batch,
    payloads_in,
    unpack_batch,
)
from schemas.codec import SCHEMA_FIELD, VERSION_FIELD, pack_fields, pack_plain_fields
from schemas.fast_decoder import (
    FAST_REFUSED,
    fast_decoder,
    new_instance,
    set_dict,
    set_extra,
    set_fields_set,
    set_private,
)
from schemas.wire_map import REQUIRED, blank_map
from services import __version__
from services.site.clock import Clock, WallClock
from services.site.network_injector import NetworkInjector
from services.site.qos import StreamKind, publisher_qos, stream_kind
from services.site.rate_loop import freeze_heap, make_thread_realtime
from services.site.sequence_tracker import IN_ORDER, SequenceTracker, SeqVerdict
from services.site.sim_time_hold import SimTimeHold
from services.site.zenoh_config import TransportOptions, open_session

log = logging.getLogger("pleura.site")

VALIDATE_SEND = os.environ.get("PLEURA_VALIDATE_SEND", "") not in ("", "0")

M = TypeVar("M", bound=Message)


def new_epoch() -> int:
    """A random sender epoch per process start (63 bits: fits every msgpack reader)."""
    return random.SystemRandom().getrandbits(63)


class Received(msgspec.Struct, Generic[M]):
    """A validated message with where and when it arrived (after the network model).

    A msgspec Struct rather than a dataclass: one is built per sample, and a Struct's
    constructor is C, where a dataclass's `__init__` is a Python call (~2 µs cold at 1 kHz)."""

    message: M
    key: str
    recv_ns: int
    verdict: SeqVerdict


class StreamCounters:
    """Receive-side counters of one key, reported in LinkStatistics."""

    # (slots: as SequenceTracker's)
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

    def snapshot(self, window_s: float) -> StreamStatistics:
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


class Publisher(Generic[M]):
    """Publishes one schema on one key with the QoS of its stream kind."""

    def __init__(self, site: Site, key: str, cls: type[M], kind: StreamKind) -> None:
        self.site = site
        self.key = key
        self.cls = cls
        self.kind = kind
        self.seq = 0
        self._stream = issubclass(cls, StreamMessage)
        self._build = VALIDATE_SEND or cls.HAS_BULK
        """`send` builds the model: to validate on sending, or to lay out bulk arrays."""
        self._pack = pack_plain_fields
        """How `send_fields` packs: plain values until a caller hands it a numpy value."""
        self._blank, self._factories = blank_map(cls)
        self._schema_name, self._schema_version = cls.SCHEMA, cls.VERSION
        self._encoding = zenoh.Encoding(encoding_for(cls))
        qos = publisher_qos(kind)
        if site.clock.name == "lockstep":
            # Simulated time waits for every sample a site announced: a sample dropped under
            # congestion would stall the run for good, and blocking costs only wall time.
            qos["congestion_control"] = zenoh.CongestionControl.BLOCK
        self._publisher = site.session.declare_publisher(key, encoding=self._encoding, **qos)
        self._held: list[bytes] | None = None
        """Lockstep, 1 kHz streams: payloads held back for the next hand-off (`flush`)."""
        if site.clock.name == "lockstep" and kind is StreamKind.CONTROL and cls.SIM_TIMED:
            self._held = []
            self._held_lock = threading.Lock()
            self._batch_encoding = zenoh.Encoding(batch_encoding(cls))

    def publish(self, **fields: Any) -> M:
        """Build (validated), stamp, encode and send a stream message; returns it."""
        return self._publish_map(fields)

    def fields(self) -> dict[str, Any]:
        """A new wire map to fill in and pass to `send_fields`: every field of the schema in
        order, defaults set, the required ones (stamps aside) still to set. A filled map may
        be kept as a template and copied (`dict.copy`) for each message."""
        fields = self._blank.copy()
        for name, factory in self._factories:
            fields[name] = factory()
        return fields

    def send(self, **fields: Any) -> None:
        """Stamp and send a message given as keywords: `send_fields` with `fields()`
        updated from them (the 1 kHz senders fill a map themselves and save about 5 µs)."""
        full = self.fields()
        full.update(fields)
        self.send_fields(full)

    def send_fields(self, fields: dict[str, Any]) -> None:
        """The 1 kHz path: stamp and encode a wire map (from `fields()`; it becomes the
        payload: do not reuse it) without building the model.

        A map with every field in place costs about half what keywords do, cold: no dict
        is built for the call, and the stamps and the tag overwrite keys it already has
        (no resize). Receivers validate every payload; set PLEURA_VALIDATE_SEND=1 (the
        tests do) to validate on the sending side too and catch a sender's bug there.
        """
        if self._build:
            self._publish_map(fields)
            return
        # `_stamp`, the schema tag and the packing, inline: cold, between two 1 kHz samples,
        # each Python call costs 1–3 µs, a large part of what the transport adds to Zenoh.
        site = self.site
        if self._stream:
            self.seq += 1
            fields["epoch"] = site.epoch
            fields["seq"] = self.seq
            # On a lockstep clock every time a site reports is simulated (RTTs included).
            fields["send_time_ns"] = (
                time.monotonic_ns() if site.sim_hold is None else site.clock.now_ns()
            )
        fields[SCHEMA_FIELD] = self._schema_name
        fields[VERSION_FIELD] = self._schema_version
        try:
            payload = self._pack(fields)
        except TypeError:
            payload = self._pack_refused(fields)
        if self._held is None and site.injector.routes["out"].get(self.key, False) is None:
            self._publisher.put(payload)  # unmodelled: the common case
        else:
            self.put_bytes(payload)

    def _publish_map(self, fields: dict[str, Any]) -> M:
        """`publish`, and `send_fields` through the model (validated, or with bulk arrays):
        the map is stamped in place, so a caller may read its stamps back; its unset fields
        and schema tag are left to the model; a map the model refuses spends no seq number."""
        self._stamp(fields)
        try:
            message = self.cls(
                **{k: v for k, v in fields.items() if v is not REQUIRED and k[0] != "_"}
            )
        except ValueError:
            self._unstamp()
            raise
        self.put(message)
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

    def _stamp(self, fields: dict[str, Any]) -> None:
        """`_publish_map`'s stamp (`send_fields` has it inline)."""
        if self._stream:
            self.seq += 1
            site = self.site
            fields["epoch"] = site.epoch
            fields["seq"] = self.seq
            fields["send_time_ns"] = (
                time.monotonic_ns() if site.sim_hold is None else site.clock.now_ns()
            )

    def put(self, message: M) -> None:
        payload = encode(message)
        self.put_bytes(payload)

    def put_bytes(self, payload: bytes) -> None:
        if self._held is not None:
            with self._held_lock:
                self._held.append(payload)
            return
        publisher = self._publisher
        injector = self.site.injector
        if injector.unmodelled(self.key, "out"):
            publisher.put(payload)  # the common case, without a closure per sample
            return
        injector.route(self.key, "out", lambda: publisher.put(payload), time.monotonic_ns())

    def flush(self) -> int:
        """Send the payloads held for the hand-off, as one sample (a batch of several, see
        schemas.batch); returns how many. Receivers need them only from the hand-off on,
        so one `put` per quantum does what one per cycle did."""
        if not self._held:
            return 0
        with self._held_lock:
            held, self._held = self._held, []
        if len(held) == 1:
            self._publisher.put(held[0])
        else:
            self._publisher.put(pack_batch(held), encoding=self._batch_encoding)
        return len(held)

    def undeclare(self) -> None:
        self._publisher.undeclare()


class Subscription(Generic[M]):
    """Validating subscriber. With a handler, each accepted message is passed to it on the
    delivery thread (keep it short); without one, messages queue for `drain`/`latest`.

    `deferred`: the delivery thread only notes the payload and its arrival time; decoding,
    validation and the handler run on the thread that calls `poll`/`drain`/`latest` (a
    1 kHz loop, once per cycle). A hot stream then never makes a second Python thread take
    the GIL in the middle of the loop's cycle: at a 0.2 ms switch interval that handover
    stretched cycles past the period whenever both cores were busy."""

    def __init__(
        self,
        site: Site,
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
        self.deferred = deferred and site.clock.name != "lockstep"
        self._realtime = site.clock.name != "lockstep"
        self.counters: dict[str, StreamCounters] = {}
        self._queue: deque[Received[M]] = deque(maxlen=maxlen)
        self._arrived: deque[tuple[str, int, bytes]] = deque(maxlen=maxlen)
        self._latest: Received[M] | None = None
        self.overflowed = 0
        self.handler_errors = 0
        self.closed = False
        self._fixed_key = key if not any(c in key for c in "*$") else None
        self._fixed_counters: StreamCounters | None = None
        if self._fixed_key is not None:
            # known as subscribed before its first sample (lockstep waits)
            self._fixed_counters = self._counters(key)
        self._fast = fast_decoder(cls) if cls is not None and not cls.HAS_BULK else None
        self._straight = self._realtime and not self.deferred
        """Samples go from the Zenoh callback straight to decoding (unless the network
        model holds them): on the real-time clock, not deferred."""
        self._stream = cls is not None and issubclass(cls, StreamMessage)
        self._subscriber = site.session.declare_subscriber(key, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        arrival = time.monotonic_ns()
        key = self._fixed_key or str(sample.key_expr)
        payload = sample.payload.to_bytes()
        if payload and payload[0] in BATCH_FIRST_BYTES:
            self._take_batch(key, arrival, payload)
        elif not self._straight or self.site.injector.routes["in"].get(key, False) is not None:
            self._take(key, arrival, payload)  # delayed, deferred or lockstep
        elif (fast := self._fast) is None or self.closed:
            self._accept(key, arrival, payload)
        else:
            # The common case: `_accept` with `FastDecoder.decode` inline. Cold, between two
            # 1 kHz samples, each Python call costs 1-3 µs; this saves the decoder's.
            try:
                values = fast.decode_values(payload)
            except FAST_REFUSED:  # decided, and explained, in full
                self._accept(key, arrival, payload, fast_refused=True)
                return
            del values[SCHEMA_FIELD], values[VERSION_FIELD]
            if len(values) != fast.count:
                values = fast.filled(values)
            message = new_instance(fast.model)
            set_dict(message, values)
            set_fields_set(message, fast.fields_set)
            set_extra(message, None)
            set_private(message, None)
            if self._stream:  # (a dict's items cost less, cold, than a model's attributes)
                self._deliver(key, arrival, message, values["epoch"], values["seq"])
            else:
                self._deliver(key, arrival, message, None, 0)

    def _take_batch(self, key: str, arrival: int, payload: bytes) -> None:
        try:
            payloads = unpack_batch(payload)
        except PayloadError as exc:
            self._invalid(key, exc)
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

    def _counters(self, key: str) -> StreamCounters:
        counters = self.counters.get(key)
        if counters is None:
            counters = self.counters[key] = StreamCounters(key)
            self.site._register_counters(counters)
        return counters

    def _note(self, key: str, recv_ns: int, payload: bytes) -> None:
        """Deferred: keep the sample for `poll` (when full, the oldest goes, counted)."""
        arrived = self._arrived
        if len(arrived) == arrived.maxlen:
            self.overflowed += 1
        arrived.append((key, recv_ns, payload))

    def poll(self) -> None:
        """Decode and hand on the deferred samples that arrived, on the calling thread."""
        arrived = self._arrived
        while arrived:
            key, recv_ns, payload = arrived.popleft()
            self._accept(key, recv_ns, payload)

    def _accept(self, key: str, recv_ns: int, payload: bytes, fast_refused: bool = False) -> None:
        """Decode (fast path first, unless it has `fast_refused` the payload already;
        pydantic for what it refuses), then `_deliver`."""
        if self.closed:
            return
        fast = self._fast
        message = fast.decode(payload) if fast is not None and not fast_refused else None
        if message is None:  # refused by the fast path: decided (and explained) in full
            try:
                message = decode(payload, self.cls or expected_schema(key))
            except PayloadError as exc:
                self._invalid(key, exc)
                return
        # (isinstance on a pydantic class is a Python-level ABC check: done once, if it can)
        if self._stream if self.cls is not None else isinstance(message, StreamMessage):
            self._deliver(key, recv_ns, message, message.epoch, message.seq)  # type: ignore[attr-defined]
        else:
            self._deliver(key, recv_ns, message, None, 0)

    def _deliver(self, key: str, recv_ns: int, message: Any, epoch: int | None, seq: int) -> None:
        """Check the sequence (of a stream message: `epoch` not None), count and hand on
        one decoded message.

        This runs for every sample of every 1 kHz stream, with caches gone cold since the
        last one, where each Python call costs 1–3 µs: so it calls as little as it can
        (the sequence check, the handler) and does the rest inline."""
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
        received = Received(message, key, recv_ns, verdict)  # type: ignore[arg-type]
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

    def _invalid(self, key: str, exc: PayloadError) -> None:
        counters = self._counters(key)
        counters.invalid[exc.reason] += 1
        self.site._log_invalid(key, exc, counters.invalid[exc.reason])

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
        if self.deferred:
            self.poll()
        return self._latest

    def undeclare(self) -> None:
        self._subscriber.undeclare()


class LatestSubscription(Generic[M]):
    """Only the newest sample of a fast stream, for a consumer much slower than it (the
    ultrasound's 25 Hz against the follower's 1 kHz state). Zenoh keeps one sample in its
    ring; nothing runs in Python per sample, and a sample is decoded only when `latest` is
    asked. It bypasses the injected network model and the per-key counters: use it for a
    consumer on the sender's own site, never for a control stream."""

    def __init__(self, site: Site, key: str, cls: type[M]) -> None:
        self.site = site
        self.key = key
        self.cls = cls
        self.invalid = 0
        self._latest: Received[M] | None = None
        self._subscriber = site.session.declare_subscriber(key, zenoh.handlers.RingChannel(1))

    def latest(self) -> Received[M] | None:
        """The newest valid message; its `recv_ns` is when this call first saw it."""
        sample = self._subscriber.try_recv()
        if sample is not None:
            try:
                message = decode(payloads_in(sample.payload.to_bytes())[-1], self.cls)
            except PayloadError as exc:
                self.invalid += 1
                self.site._log_invalid(self.key, exc, self.invalid)
            else:
                self._latest = Received(message, self.key, time.monotonic_ns(), SeqVerdict.IN_ORDER)  # type: ignore[arg-type]
        return self._latest

    def undeclare(self) -> None:
        self._subscriber.undeclare()


class Site:
    """One pleura site (leader, follower, anatomy, recorder, ...) on one Zenoh session."""

    def __init__(
        self,
        name: str,
        session: str,
        transport: TransportOptions | None = None,
        *,
        clock: Clock | None = None,
        injector: NetworkInjector | None = None,
        seed: int = 0,
        parameters: dict[str, Any] | None = None,
        stats_period_s: float = 1.0,
        rt_priority: int | None = None,
        freeze_gc: bool = True,
    ) -> None:
        """`rt_priority`: run the site's threads under SCHED_FIFO at this priority, where the
        system allows it. Set before the session opens, so Zenoh's own threads inherit it: a
        1 kHz site's network threads then wake as promptly as its loop (they block on their
        sockets; nothing spins).

        `freeze_gc`: once open, freeze the heap (`rate_loop.freeze_heap`), as a fixed-rate
        loop does when it starts: a site without a loop (a recorder, a receiver of delayed
        samples) otherwise stalls 17–25 ms here in a full collection, and the delay line
        releases that late."""
        self.name = name
        self.keys = SessionKeys(session)
        self.transport = transport or TransportOptions.for_site(name)
        self.clock: Clock = clock or WallClock()
        self.injector = injector or NetworkInjector(seed=seed)
        self.seed = seed
        self.parameters = dict(parameters or {})
        self.epoch = new_epoch()
        self.stats_period_s = stats_period_s
        self.rt_priority = rt_priority
        self.freeze_gc = freeze_gc
        self.session: zenoh.Session = None  # type: ignore[assignment]
        self._counters: list[StreamCounters] = []
        self._counters_by_key: dict[str, list[StreamCounters]] = {}
        self._publishers: dict[tuple[str, str], Publisher[Any]] = {}
        self._subscriptions: list[Subscription[Any]] = []
        self._declared: list[Any] = []
        self._stop = threading.Event()
        self._stats_thread: threading.Thread | None = None
        self.extra_statistics: Callable[[], dict[str, Any]] | None = None
        self._settings_message: SiteSettings | None = None
        self.sim_hold: SimTimeHold | None = None
        """On a lockstep clock: where simulated-time messages wait for their due time."""

    # -- lifetime ---------------------------------------------------------------------
    def open(self) -> Site:
        if self.rt_priority:
            make_thread_realtime(self.rt_priority)
        self.session = open_session(self.transport)
        self._declared.append(self.session.liveliness().declare_token(self.keys.alive(self.name)))
        self._declared.append(
            self.session.declare_queryable(
                self.keys.settings_latest(self.name), self._answer_settings
            )
        )
        self._declared.append(
            self.session.declare_queryable(self.keys.net_control(self.name), self._answer_net)
        )
        self.declare_latest(self.keys.net_settings_latest(self.name), self.network_settings)
        self.publish_settings()
        if self.stats_period_s > 0:
            self._stats_thread = threading.Thread(
                target=self._stats_loop, name=f"{self.name}-stats", daemon=True
            )
            self._stats_thread.start()
        if self.freeze_gc:
            freeze_heap()
        return self

    def close(self) -> None:
        """Stop statistics, undeclare subscriptions (no callback runs after this), close."""
        self._stop.set()
        if self._stats_thread is not None:
            self._stats_thread.join(timeout=2.0)
        for subscription in self._subscriptions:
            subscription.closed = True
        self.injector.close()
        if (report := getattr(self.clock, "report", None)) is not None:
            log.info("%s", report())  # a lockstep clock's hand-off waits
        if self.session is not None and not self.session.is_closed():
            self.flush_held()  # a lockstep site's last cycles are recorded too
            for subscription in self._subscriptions:
                try:
                    subscription.undeclare()
                except zenoh.ZError:
                    pass
            self.session.close()

    def __enter__(self) -> Site:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def enable_sim_hold(self, driver_epoch: int | None, lag_peer_ns: int) -> SimTimeHold:
        """Lockstep: hold simulated-time messages until they are due (see SimTimeHold); the
        injected network model then acts in simulated time, on what this site receives."""
        self.sim_hold = SimTimeHold(self.epoch, driver_epoch, lag_peer_ns)
        try:
            self.check_rules_for_clock(self.injector.rules)
        except ValueError:
            self.sim_hold = None
            raise
        return self.sim_hold

    def check_rules_for_clock(self, rules: list[Any]) -> None:
        """On the lockstep clock only rules on received samples are simulated."""
        outgoing = [r.key_expr for r in rules if r.direction == "out"]
        if self.sim_hold is not None and outgoing:
            raise ValueError(
                f"network rules on sent samples ({', '.join(outgoing)}) are not simulated on "
                "the lockstep clock: give them to the receiving site (direction in)"
            )

    # -- streams ----------------------------------------------------------------------
    def publisher(self, key: str, cls: type[M], kind: StreamKind | None = None) -> Publisher[M]:
        """A publisher of `cls` on `key`, with the QoS of the key's stream kind by default."""
        kind = kind or stream_kind(key)
        found = self._publishers.get((key, cls.SCHEMA))
        if found is None:
            found = self._publishers[(key, cls.SCHEMA)] = Publisher(self, key, cls, kind)
        return found  # type: ignore[return-value]

    def subscribe(
        self,
        key: str,
        cls: type[M] | None = None,
        handler: Callable[[Received[M]], None] | None = None,
        *,
        maxlen: int = 4096,
        deferred: bool = False,
    ) -> Subscription[M]:
        """`deferred`: decode on the thread that polls (see Subscription), not on Zenoh's."""
        subscription = Subscription(self, key, cls, handler, maxlen, deferred)
        self._subscriptions.append(subscription)
        return subscription

    def subscribe_latest(self, key: str, cls: type[M]) -> LatestSubscription[M]:
        """Newest-sample-only view of a fast stream (see LatestSubscription)."""
        return LatestSubscription(self, key, cls)

    def event(
        self, kind: str, detail: str = "", point: str | None = None, **values: float
    ) -> ExamEvent:
        """Publish an exam or safety event on the session's event key."""
        publisher = self.publisher(self.keys.exam_events, ExamEvent, StreamKind.EVENT)
        sim_time = self.clock.now_ns() if self.sim_hold is not None else None
        return publisher.publish(
            site=self.name, kind=kind, detail=detail, point=point, values=values,
            sim_time_ns=sim_time,
        )  # fmt: skip

    def query_latest(self, key: str, cls: type[M], timeout_s: float = 2.0) -> M | None:
        """Ask a `latest` queryable (late joiners); None if nobody answered in time."""
        for reply in self.session.get(key, timeout=timeout_s):
            if reply.ok is None:
                continue
            try:
                return decode(reply.ok.payload.to_bytes(), cls)  # type: ignore[return-value]
            except PayloadError as exc:
                log.warning("latest reply on %s rejected: %s", key, exc)
        return None

    def declare_latest(self, key: str, current: Callable[[], Message | None]) -> None:
        """Answer `key` with whatever `current()` returns (nothing while it returns None)."""

        def answer(query: zenoh.Query) -> None:
            message = current()
            if message is not None:
                query.reply(
                    key, encode(message), encoding=zenoh.Encoding(encoding_for(type(message)))
                )

        self._declared.append(self.session.declare_queryable(key, answer))

    # -- settings and statistics ------------------------------------------------------
    def publish_settings(self, **parameters: Any) -> SiteSettings:
        self.parameters.update(parameters)
        publisher = self.publisher(self.keys.settings(self.name), SiteSettings, StreamKind.EVENT)
        self._settings_message = publisher.publish(
            site=self.name,
            session=self.keys.session,
            software_version=__version__,
            seed=self.seed,
            clock=self.clock.name,
            parameters=self.parameters,
        )
        self.publish_network_settings()
        return self._settings_message

    def network_settings(self) -> NetworkSettings:
        return NetworkSettings(
            epoch=self.epoch,
            seq=0,
            send_time_ns=time.monotonic_ns(),
            site=self.name,
            seed=self.injector.seed,
            rules=self.injector.rules,
        )

    def publish_network_settings(self) -> None:
        publisher = self.publisher(
            self.keys.net_settings(self.name), NetworkSettings, StreamKind.EVENT
        )
        publisher.publish(site=self.name, seed=self.injector.seed, rules=self.injector.rules)

    def _answer_settings(self, query: zenoh.Query) -> None:
        if self._settings_message is not None:
            query.reply(
                self.keys.settings_latest(self.name),
                encode(self._settings_message),
                encoding=zenoh.Encoding(encoding_for(SiteSettings)),
            )

    def _answer_net(self, query: zenoh.Query) -> None:
        from services.site.network_control import answer_network_query

        answer_network_query(self, query)

    def _register_counters(self, counters: StreamCounters) -> None:
        self._counters.append(counters)
        self._counters_by_key.setdefault(counters.key, []).append(counters)

    def received_seq(self, key: str, epoch: int) -> int | None:
        """Highest sequence number from sender `epoch` delivered on `key` (None: not subscribed).

        Delivered means queued for `drain` or handled, so a lockstep cycle that waits for it
        is sure to see the message.
        """
        found = self._counters_by_key.get(key)
        if not found:
            return None
        return max(c.delivered.get(epoch, 0) for c in found)

    def flush_held(self) -> None:
        """A lockstep hand-off: send what every stream held back (see Publisher.flush)."""
        for publisher in list(self._publishers.values()):
            publisher.flush()

    def published_seqs(self) -> dict[str, int]:
        """Last sequence number sent on each of this site's stream keys."""
        return {key: p.seq for (key, _), p in self._publishers.items() if p.seq}

    def statistics(self) -> LinkStatistics:
        extra = self.extra_statistics() if self.extra_statistics else {}
        return LinkStatistics(
            epoch=self.epoch,
            seq=0,
            send_time_ns=time.monotonic_ns(),
            site=self.name,
            window_s=self.stats_period_s,
            streams=[c.snapshot(self.stats_period_s) for c in list(self._counters)],
            injected_dropped=self.injector.dropped,
            injected_delayed=self.injector.delayed,
            **extra,
        )

    def _stats_loop(self) -> None:
        publisher = self.publisher(
            self.keys.net_stats(self.name), LinkStatistics, StreamKind.TELEMETRY
        )
        while not self._stop.wait(self.stats_period_s):
            try:
                self.publish_network_settings()  # the settings in force, 1 Hz, for recordings
                stats = self.statistics()
                publisher.publish(
                    **{
                        k: v
                        for k, v in stats.__dict__.items()
                        if k not in ("epoch", "seq", "send_time_ns")
                    }
                )
            except Exception:  # statistics must never take a site down
                log.exception("link statistics failed")

    _LOG_FIRST = 5

    def _log_invalid(self, key: str, exc: PayloadError, count: int) -> None:
        if count <= self._LOG_FIRST or count % 1000 == 0:
            log.warning("dropped payload on %s (%s, #%d): %s", key, exc.reason, count, exc)
