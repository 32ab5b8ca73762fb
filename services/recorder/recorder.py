"""`pleura record`: every sample on `pleura/**` (or given key expressions) into one MCAP file.

Thin Zenoh edge: the subscriber callback only copies the key, encoding and payload bytes
with the receive time (each message of a lockstep site's batch on its own) into a bounded
queue (a full queue is counted, never blocks Zenoh); one writer thread turns the queue into
MCAP records (raw payload bytes, no re-encoding), keeps the run's metadata current and
closes chunks by size or age. Stopping (SIGINT/SIGTERM) closes the Zenoh session first,
drains the queue, then writes the summary and indexes.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import ormsgpack
import zenoh

from schemas import PayloadError, SessionKeys
from schemas.batch import element_encoding, is_batch, unpack_batch
from services.recorder.mcap_sink import McapSink
from services.recorder.run_metadata import RunMetadata
from services.recorder.sample_queue import RawSample, SampleQueue
from services.site.rate_loop import make_thread_realtime
from services.site.zenoh_config import TransportOptions, open_session

log = logging.getLogger("pleura.recorder")

ALL_KEYS = "pleura/**"
ALIVE_ALL = "pleura/*/alive/*"
METADATA_KEYS = ("pleura/*/settings/*", "pleura/*/net/*/settings", "pleura/*/anatomy/model")
"""Keys always followed for the metadata, recorded as messages only if `keys` covers them."""

_BATCH = 2000
QUERY_DELAY_NS = 300_000_000
QUERY_RETRY_NS = 1_000_000_000
QUERY_ATTEMPTS = 4
"""Late-joiner queries: first 0.3 s after a site appears, then each second while unanswered."""


@dataclass
class RecorderOptions:
    output: Path
    keys: list[str] = field(default_factory=lambda: [ALL_KEYS])
    transport: TransportOptions = field(
        default_factory=lambda: TransportOptions.for_site("recorder")
    )
    session: str | None = None
    queue_size: int = 65536
    chunk_size: int = 1 << 20
    chunk_interval_s: float = 1.0
    compression: str = "zstd"
    query_timeout_s: float = 2.0
    site_name: str = "recorder"
    """Liveliness token `pleura/{session}/alive/{site_name}` (only with a session)."""
    rt_priority: int | None = None
    """Run the recorder, its Zenoh threads included, under SCHED_FIFO (opt-in, Linux)."""
    throttle_s: float = 0.0
    """Sleep per written sample: simulates a slow disk (tests of the full-queue count)."""


def _fields(payload: bytes) -> dict[str, Any] | None:
    try:
        fields = ormsgpack.unpackb(payload)
    except Exception:  # not msgpack: record it anyway, without a sender time
        return None
    return fields if isinstance(fields, dict) else None


def _messages(encoding: str, payload: bytes) -> list[tuple[str, bytes]]:
    """The messages a sample carries, each with its own encoding: a lockstep site's batch
    (schemas.batch) is recorded as the messages in it; a malformed batch as it came."""
    inner = element_encoding(encoding)
    if inner is None or not is_batch(payload):
        return [(encoding, payload)]
    try:
        return [(inner, element) for element in unpack_batch(payload)]
    except PayloadError:
        return [(encoding, payload)]


class Recorder:
    """Subscribes, queues, writes. `start()`, then `poll()` now and then, then `stop()`."""

    def __init__(self, options: RecorderOptions) -> None:
        self.options = options
        self.queue = SampleQueue(options.queue_size)
        self.meta = RunMetadata(keys=list(options.keys), session=options.session)
        self.sink: McapSink | None = None
        self.session: zenoh.Session | None = None
        self._declared: list[Any] = []
        self._control: collections.deque[tuple[str, str, bool]] = collections.deque()
        self._to_query: collections.deque[tuple[str, int, int]] = collections.deque()
        """(alive key, not before monotonic ns, attempts left) of sites to ask."""
        self._answered: set[str] = set()
        self._written_keys: set[str] = set()
        self._side: collections.deque[RawSample] = collections.deque()
        self._closing = threading.Event()
        self._writer: threading.Thread | None = None
        self.summary: dict[str, Any] = {}
        self.write_errors = 0
        self.received = 0
        """Samples the recording callbacks saw (written + dropped once drained)."""

    # -- lifetime -----------------------------------------------------------------------
    def start(self) -> Recorder:
        opts = self.options
        if opts.rt_priority is not None:  # first: the threads started below inherit it
            make_thread_realtime(opts.rt_priority)
        self.sink = McapSink(
            opts.output,
            chunk_size=opts.chunk_size,
            chunk_interval_s=opts.chunk_interval_s,
            compression=opts.compression,
        )
        self.sink.add_metadata("pleura.recording", self.meta.recording_record())
        self._writer = threading.Thread(target=self._write_loop, name="recorder-writer")
        self._writer.start()
        try:
            self._subscribe()
        except BaseException:
            self.stop()
            raise
        return self

    def _subscribe(self) -> None:
        opts = self.options
        self.session = open_session(opts.transport)
        for key in opts.keys:
            self._declared.append(self.session.declare_subscriber(key, self._on_recorded))
        for key in METADATA_KEYS:
            if not any(zenoh.KeyExpr(k).includes(zenoh.KeyExpr(key)) for k in opts.keys):
                self._declared.append(self.session.declare_subscriber(key, self._on_meta_only))
        alive = f"{SessionKeys(opts.session).prefix}/alive/*" if opts.session else ALIVE_ALL
        self._declared.append(
            self.session.liveliness().declare_subscriber(alive, self._on_alive, history=True)
        )
        if opts.session:  # declared last: once it is seen, the subscribers are in place
            token = SessionKeys(opts.session).alive(opts.site_name)
            self._declared.append(self.session.liveliness().declare_token(token))

    def stop(self) -> dict[str, Any]:
        """Stop receiving, write what is queued, finish the file; returns the summary."""
        if self.session is not None and not self.session.is_closed():
            self.session.close()
        self._closing.set()
        if self._writer is not None:
            self._writer.join()
        return self.summary

    def __enter__(self) -> Recorder:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # -- Zenoh callbacks: copy and enqueue, nothing else --------------------------------
    def _on_recorded(self, sample: zenoh.Sample) -> None:
        recv = time.monotonic_ns()
        if sample.kind != zenoh.SampleKind.PUT:
            return
        key = str(sample.key_expr)
        for encoding, payload in _messages(str(sample.encoding), sample.payload.to_bytes()):
            self.received += 1
            self.queue.offer(RawSample(key, encoding, payload, recv, True))

    def _on_meta_only(self, sample: zenoh.Sample) -> None:
        recv = time.monotonic_ns()
        if sample.kind == zenoh.SampleKind.PUT:
            key = str(sample.key_expr)
            for encoding, payload in _messages(str(sample.encoding), sample.payload.to_bytes()):
                self._side.append(RawSample(key, encoding, payload, recv, False))

    def _on_alive(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        alive = sample.kind == zenoh.SampleKind.PUT
        self._control.append(("alive", key, alive))
        if alive:
            # A site's queryables reach us a little after its token: ask a bit later, and
            # again while nobody answered.
            self._to_query.append((key, time.monotonic_ns() + QUERY_DELAY_NS, QUERY_ATTEMPTS))

    # -- main thread: ask late-joiner queryables -----------------------------------------
    def poll(self) -> None:
        """Ask each newly seen site for its settings and network rules, and the session for
        its anatomy model (from the main thread: a Zenoh callback must not query)."""
        now = time.monotonic_ns()
        later = []
        while self._to_query:
            alive_key, not_before, attempts = self._to_query.popleft()
            parts = alive_key.split("/")
            if len(parts) != 4 or self.session is None:
                continue
            if now < not_before:
                later.append((alive_key, not_before, attempts))
                continue
            keys = SessionKeys(parts[1])
            site = parts[3]
            asks = [
                (keys.settings_latest(site), keys.settings(site)),
                (keys.net_settings_latest(site), keys.net_settings(site)),
                (keys.anatomy_latest, keys.anatomy_model),
            ]
            if attempts == QUERY_ATTEMPTS:  # a (re)appearance: ask everything again
                self._answered.difference_update(q for q, _ in asks)
            pending = [(q, k) for q, k in asks if q not in self._answered]
            for query_key, as_key in pending:
                try:
                    self.session.get(
                        query_key,
                        self._reply_handler(query_key, as_key),
                        timeout=self.options.query_timeout_s,
                    )
                except zenoh.ZError as exc:
                    log.warning("query %s failed: %s", query_key, exc)
            if pending and attempts > 1:
                later.append((alive_key, now + QUERY_RETRY_NS, attempts - 1))
        self._to_query.extend(later)

    def _records(self, key: str) -> bool:
        """`key` is among the keys this recording was asked to hold."""
        return any(zenoh.KeyExpr(k).includes(zenoh.KeyExpr(key)) for k in self.options.keys)

    def _reply_handler(self, query_key: str, as_key: str):
        def on_reply(reply: zenoh.Reply) -> None:
            sample = reply.ok
            if sample is not None:
                if query_key in self._answered:
                    return  # a retry's duplicate
                self._answered.add(query_key)
                # What was published before we joined is recorded as a message on its key
                # (a replay then republishes it); if the key is already in the file, the
                # answer only feeds the metadata.
                self._side.append(
                    RawSample(
                        as_key,
                        str(sample.encoding),
                        sample.payload.to_bytes(),
                        time.monotonic_ns(),
                        as_key not in self._written_keys and self._records(as_key),
                    )
                )

        return on_reply

    # -- writer thread --------------------------------------------------------------------
    def _write_loop(self) -> None:
        sink = self.sink
        assert sink is not None
        throttle = self.options.throttle_s
        try:
            while True:
                closing = self._closing.is_set()
                item = self.queue.get(0.05)
                batch = 0
                while item is not None:
                    self._write(sink, item)
                    if throttle:
                        time.sleep(throttle)
                    batch += 1
                    # Bounded batches: metadata and the chunk age are served under load too.
                    item = self.queue.get_nowait() if batch < _BATCH else None
                self._drain_side(sink)
                sink.close_chunk_if_old()
                if closing and self.queue.depth() == 0:
                    break
            self._drain_side(sink)
            self.summary = self._summary()
            for name, data in self.meta.final_records(self.summary):
                sink.add_metadata(name, data)
        finally:
            sink.finish()

    def _write(self, sink: McapSink, item: RawSample) -> None:
        fields = _fields(item.payload)
        log_time = self.meta.log_time(item.recv_ns)
        if item.record:
            sent = fields.get("send_time_ns") if fields is not None else None
            publish_time = sent if isinstance(sent, int) and sent >= 0 else log_time
            self._written_keys.add(item.key)
            try:
                sink.write(item.key, item.encoding, item.payload, log_time, publish_time)
            except Exception:  # one unwritable sample must not end the recording
                self.write_errors += 1
                log.exception("could not write a sample of %s", item.key)
        for name, data in self.meta.on_sample(item.key, fields):
            sink.add_metadata(name, data)

    def _drain_side(self, sink: McapSink) -> None:
        while self._control:
            _, key, alive = self._control.popleft()
            for name, data in self.meta.on_liveliness(key, alive):
                sink.add_metadata(name, data)
        while self._side:
            self._write(sink, self._side.popleft())

    def _summary(self) -> dict[str, Any]:
        sink = self.sink
        assert sink is not None
        return {
            "file": str(sink.path),
            "received": self.received,
            "written": sink.written,
            "dropped": self.queue.dropped,
            "queue_max": self.queue.depth_max,
            "queue_size": self.queue.maxsize,
            "write_errors": self.write_errors,
            "chunks": sink.chunks_total,
            "duration_s": round((time.monotonic_ns() - self.meta.mono_start_ns) / 1e9, 3),
            "sessions": sorted(self.meta.sessions),
            "sites": sorted(self.meta.sites),
        }

    @property
    def written(self) -> int:
        return self.sink.written if self.sink is not None else 0
