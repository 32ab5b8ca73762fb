"""`pleura replay`: republish a recording on its keys with its original timing and encoding.

Timing follows an absolute schedule: message i goes out at
`pass_start + (log_time_i - log_time_first) / rate` on the monotonic clock (sleep, then a
short spin), so errors do not accumulate as they would with sleep(delta). A window whose
payloads fit 64 MiB is read into memory first, so the publishing thread shares the process
with nobody; a larger one streams through a read-ahead thread and a bounded queue. Pass 0
sends the recorded bytes unchanged; each further `--loop` pass gets fresh sender epochs
(see `epoch_rewrite`). Each key is published with the QoS its live site uses. Conventions
follow `ros2 bag play`: --rate, --loop, --start-offset, --playback-duration, --delay,
--topics/--keys, --exclude.
"""

from __future__ import annotations

import gc
import logging
import os
import queue
import random
import struct
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import zenoh
from mcap.exceptions import McapError
from mcap.reader import make_reader

from schemas import remap_session
from services.recorder.epoch_rewrite import EpochRewriter
from services.site.qos import qos_for_key
from services.site.rate_loop import make_thread_realtime
from services.site.zenoh_config import TransportOptions, open_session

log = logging.getLogger("pleura.replay")

_END = None
_Item = tuple[int, int, bytes]
"""(log_time, channel id, payload)."""
_LATENESS_KEEP = 1 << 20
_START_LEAD_NS = 2_000_000


@dataclass
class ReplayOptions:
    path: Path
    transport: TransportOptions = field(default_factory=lambda: TransportOptions.for_site("replay"))
    rate: float = 1.0
    loops: int = 1
    """Passes over the file; 0 loops until stopped."""
    keys: list[str] = field(default_factory=list)
    exclude: list[str] = field(default_factory=list)
    start_s: float = 0.0
    duration_s: float | None = None
    remap_session: str | None = None
    delay_s: float = 0.0
    wait_matching_s: float = 0.0
    """Wait up to this long for every key to have a subscriber before the first message."""
    spin_s: float = 0.0003
    """The last part of each wait is a busy wait (OS sleeps overshoot by 50–100 µs)."""
    read_ahead: int = 10000
    """Messages decoded ahead of the schedule (at most `read_ahead_bytes` of payload)."""
    read_ahead_bytes: int = 64 << 20
    rt_priority: int | None = None
    """Run the replay, its Zenoh threads included, under SCHED_FIFO at this priority
    (opt-in; Linux with CAP_SYS_NICE): what keeps the schedule on a loaded machine."""
    congestion: str = "live"
    """"live": the QoS each key has on the live sites; "block": never drop (complete
    replays into a recorder or an analysis, at the price of stalls under congestion)."""


@dataclass
class ReplayReport:
    published: int = 0
    passes: int = 0
    keys: list[str] = field(default_factory=list)
    rewritten: int = 0
    lateness_us_p50: float = 0.0
    lateness_us_p99: float = 0.0
    lateness_us_max: float = 0.0
    stopped: bool = False
    preloaded: bool = False
    """True when the whole window was read into memory before the first message."""

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def _matches(key: str, exprs: list[str]) -> bool:
    target = zenoh.KeyExpr(key)
    return any(zenoh.KeyExpr(e).intersects(target) for e in exprs)


@dataclass
class _Channel:
    topic: str
    out_key: str
    encoding: str


class Replayer:
    def __init__(self, options: ReplayOptions) -> None:
        if options.rate <= 0:
            raise ValueError("--rate must be positive")
        if options.congestion not in ("live", "block"):
            raise ValueError("--congestion must be live or block")
        if options.loops < 0:
            raise ValueError("--loops must be 0 (forever) or more")
        self.options = options
        self._stop = threading.Event()
        self._halt = threading.Event()
        """Ends the read-ahead thread (set by stop() and when publishing ends)."""
        self.rewriter = EpochRewriter(salt=random.SystemRandom().getrandbits(63))
        self._lateness: list[int] = []
        self._read_error: BaseException | None = None
        self._produced_bytes = 0  # written by the read-ahead thread only
        self._consumed_bytes = 0  # written by the publishing thread only

    def stop(self) -> None:
        self._stop.set()
        self._halt.set()

    # -- the file ---------------------------------------------------------------------------
    def _channels(self, reader: Any) -> dict[int, _Channel]:
        try:
            summary = reader.get_summary()
        except (McapError, struct.error, ValueError):
            summary = None  # a truncated file: no footer where the reader looks for it
        if summary is None:
            raise ValueError(
                f"{self.options.path} has no summary (recording not finished?): "
                "run `pleura inspect --recover FILE` first"
            )
        chosen: dict[int, _Channel] = {}
        for cid, channel in summary.channels.items():
            topic = channel.topic
            if self.options.keys and not _matches(topic, self.options.keys):
                continue
            if self.options.exclude and _matches(topic, self.options.exclude):
                continue
            encoding = channel.metadata.get("zenoh_encoding", "")
            if not encoding:
                schema = summary.schemas.get(channel.schema_id)
                encoding = f"application/msgpack;{schema.name}" if schema else ""
            out_key = topic
            if self.options.remap_session:
                out_key = remap_session(topic, self.options.remap_session)
            chosen[cid] = _Channel(topic, out_key, encoding)
        return chosen

    def _window(self, reader: Any) -> tuple[int, int | None]:
        stats = reader.get_summary().statistics
        start = (stats.message_start_time if stats else 0) + int(self.options.start_s * 1e9)
        end = None
        if self.options.duration_s is not None:
            end = start + int(self.options.duration_s * 1e9)
        return start, end

    def _one_pass(self, reader: Any, channels: dict[int, _Channel]) -> Iterator[_Item]:
        """(log_time, channel id, recorded payload) of the window, in log-time order."""
        start, end = self._window(reader)
        topics = sorted({c.topic for c in channels.values()})
        for _, channel, message in reader.iter_messages(
            topics=topics, start_time=start, end_time=end, log_time_order=True
        ):
            if channel.id in channels:
                yield message.log_time, channel.id, message.data

    def _pass_indices(self) -> Iterator[int]:
        pass_index = 0
        while not self._halt.is_set() and not (
            self.options.loops and pass_index >= self.options.loops
        ):
            yield pass_index
            pass_index += 1

    def _preload(self, channels: dict[int, _Channel]) -> list[_Item] | None:
        """The whole window in memory if its payloads fit `read_ahead_bytes`, else None.

        Preferred: nothing else then runs in the process during playback, so the publishing
        thread never waits for the GIL held by a reader that the OS has descheduled."""
        items: list[_Item] = []
        total = 0
        with open(self.options.path, "rb") as stream:
            for item in self._one_pass(make_reader(stream), channels):
                total += len(item[2])
                if total > self.options.read_ahead_bytes:
                    return None
                items.append(item)
        return items

    def _from_memory(self, items: list[_Item]) -> Iterator[tuple[int, int, int, bytes]]:
        for pass_index in self._pass_indices():
            if not items:
                return
            for log_time, cid, data in items:
                yield pass_index, log_time, cid, self.rewriter.rewrite(pass_index, data)

    def _streamed(self, channels: dict[int, _Channel]) -> Iterator[tuple[int, int, int, bytes]]:
        """Windows too large for memory: a read-ahead thread fills a bounded queue."""
        out: queue.Queue = queue.Queue(maxsize=self.options.read_ahead)
        primed = threading.Event()
        thread = threading.Thread(
            target=self._read_ahead,
            args=(out, channels, primed),
            name="replay-read-ahead",
            daemon=True,
        )
        thread.start()
        primed.wait()  # start with a lead, not racing the reader
        try:
            while True:
                item = out.get()
                if item is _END:
                    return
                self._consumed_bytes += len(item[3])
                yield item
        finally:
            self._halt.set()
            while thread.is_alive():
                try:
                    out.get_nowait()
                except queue.Empty:
                    thread.join(0.05)

    def _read_ahead(
        self, out: queue.Queue, channels: dict[int, _Channel], primed: threading.Event
    ) -> None:
        prime = max(1, self.options.read_ahead // 2)
        try:
            with open(self.options.path, "rb") as stream:
                reader = make_reader(stream)
                for pass_index in self._pass_indices():
                    sent_any = False
                    for log_time, cid, payload in self._one_pass(reader, channels):
                        data = self.rewriter.rewrite(pass_index, payload)
                        while (
                            self._produced_bytes - self._consumed_bytes
                            > self.options.read_ahead_bytes
                            and not self._halt.is_set()
                        ):
                            primed.set()
                            time.sleep(0.005)
                        self._produced_bytes += len(data)
                        if not self._put(out, (pass_index, log_time, cid, data)):
                            return
                        sent_any = True
                        if out.qsize() >= prime:
                            primed.set()
                    primed.set()
                    if not sent_any:
                        break
        except BaseException as exc:  # surfaced by run()
            self._read_error = exc
        finally:
            primed.set()
            self._put(out, _END)

    def _put(self, out: queue.Queue, item: Any) -> bool:
        while not self._halt.is_set():
            try:
                out.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    # -- timing -----------------------------------------------------------------------------
    def _wait_until(self, target_ns: int) -> bool:
        spin_ns = int(self.options.spin_s * 1e9)
        while True:
            remaining = target_ns - time.monotonic_ns()
            if remaining <= 0:
                return True
            if self._stop.is_set():
                return False
            if remaining > spin_ns:
                time.sleep(min(remaining - spin_ns, 50_000_000) / 1e9)

    def _qos(self, key: str) -> dict[str, object]:
        qos = qos_for_key(key)
        if self.options.congestion == "block":
            qos["congestion_control"] = zenoh.CongestionControl.BLOCK
        return qos

    def _wait_matching(self, publishers: dict[int, zenoh.Publisher]) -> None:
        deadline = time.monotonic() + self.options.wait_matching_s
        while time.monotonic() < deadline and not self._stop.is_set():
            if all(p.matching_status for p in publishers.values()):
                return
            time.sleep(0.01)
        missing = [str(p.key_expr) for p in publishers.values() if not p.matching_status]
        if missing and self.options.wait_matching_s > 0:
            log.warning("no subscriber yet on %s; replaying anyway", ", ".join(missing))

    # -- run --------------------------------------------------------------------------------
    def run(self) -> ReplayReport:
        opts = self.options
        with open(opts.path, "rb") as stream:
            channels = self._channels(make_reader(stream))
        report = ReplayReport(keys=sorted({c.out_key for c in channels.values()}))
        if not channels:
            log.warning("no channel of %s matches the key filters", opts.path)
            return report
        old_switch = sys.getswitchinterval()
        sys.setswitchinterval(1e-4)  # a read-ahead thread must not hold the GIL for 5 ms
        gc_was_enabled = gc.isenabled()
        gc.disable()  # a full collection is milliseconds; the replay loop makes no cycles
        # Real-time before the session opens: Zenoh's threads, started by it, inherit it.
        realtime = opts.rt_priority is not None and make_thread_realtime(opts.rt_priority)
        try:
            with open_session(opts.transport) as session:
                publishers = {
                    cid: session.declare_publisher(
                        c.out_key, encoding=zenoh.Encoding(c.encoding), **self._qos(c.out_key)
                    )
                    for cid, c in channels.items()
                }
                if opts.wait_matching_s > 0:
                    self._wait_matching(publishers)
                if opts.delay_s > 0:
                    self._stop.wait(opts.delay_s)
                self._publish(publishers, channels, report)
                for publisher in publishers.values():
                    publisher.undeclare()
        finally:
            if realtime:
                os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
            sys.setswitchinterval(old_switch)
            if gc_was_enabled:
                gc.enable()
        if self._read_error is not None:
            raise self._read_error
        late = np.asarray(self._lateness, dtype=np.float64) / 1e3
        if late.size:
            report.lateness_us_p50 = float(np.percentile(late, 50))
            report.lateness_us_p99 = float(np.percentile(late, 99))
            report.lateness_us_max = float(late.max())
        report.rewritten = self.rewriter.rewritten
        report.stopped = self._stop.is_set()
        return report

    def _publish(
        self,
        publishers: dict[int, zenoh.Publisher],
        channels: dict[int, _Channel],
        report: ReplayReport,
    ) -> None:
        preloaded = self._preload(channels)
        source = self._from_memory(preloaded) if preloaded is not None else self._streamed(channels)
        report.preloaded = preloaded is not None
        rate = self.options.rate
        current_pass = -1
        pass_start = base = last_log = 0
        count_in_pass = 0
        lateness = self._lateness
        try:
            for pass_index, log_time, cid, data in source:
                if self._stop.is_set():
                    break
                if pass_index != current_pass:
                    if current_pass < 0:
                        pass_start = time.monotonic_ns() + _START_LEAD_NS
                    else:  # the next pass follows after one mean message interval
                        span = last_log - base
                        gap = span / max(count_in_pass - 1, 1)
                        pass_start = pass_start + int((span + gap) / rate)
                    current_pass, base, count_in_pass = pass_index, log_time, 0
                    report.passes += 1
                target = pass_start + int((log_time - base) / rate)
                if not self._wait_until(target):
                    break
                lateness_ns = time.monotonic_ns() - target
                publishers[cid].put(data)
                if len(lateness) < _LATENESS_KEEP:
                    lateness.append(lateness_ns)
                last_log = log_time
                count_in_pass += 1
                report.published += 1
        finally:
            self._halt.set()
            close = getattr(source, "close", None)
            if close is not None:
                close()
