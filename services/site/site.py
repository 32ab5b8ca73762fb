"""A site: one Zenoh session, its lifetime, and the publishers and subscriptions on it.

This is the thin edge every service stands on. A site opens its session, holds a liveliness
token (`.../alive/{site}`), says what it is (settings_and_statistics: settings, network
settings, link statistics once a second) and closes in order. Its streams:

- `publisher(key, cls)`: two send paths, `publish(message or **fields)` for models and
  `fields()` + `send_fields(map)` for the 1 kHz wire maps (publisher.py, fast_path.py);
- `subscribe(key, cls, handler)`: every payload decoded, validated, sequence-checked and
  counted, a bad one dropped with its reason (subscription.py);
- `subscribe_latest(key, cls)`: the newest sample only, for a slow consumer
  (latest_subscription.py).

Both directions pass through the site's injected network model (network_injector). On the
lockstep clock (lockstep.py) a site holds simulated-time messages until they are due
(`enable_sim_hold`, sim_time_hold.py) and sends its 1 kHz streams once per hand-off
(`flush_held`, hand_off_batch.py).
"""

from __future__ import annotations

import logging
import random
from collections.abc import Callable
from typing import Any, TypeVar

import zenoh

from schemas import (
    LatencyRule,
    LinkStatistics,
    Message,
    PayloadError,
    SessionKeys,
    SiteSettings,
    decode,
    encode,
    encoding_for,
)
from services.site.clock import Clock, WallClock
from services.site.latest_subscription import LatestSubscription
from services.site.network_injector import NetworkInjector
from services.site.publisher import Publisher
from services.site.qos import StreamKind, stream_kind
from services.site.rate_loop import freeze_heap, make_thread_realtime
from services.site.received import Received
from services.site.settings_and_statistics import SettingsAndStatistics
from services.site.sim_time_hold import SimTimeHold
from services.site.stream_counters import ReceivedStreams
from services.site.subscription import Subscription
from services.site.zenoh_config import TransportOptions, open_session

__all__ = ["Received", "Site", "new_epoch"]
"""`Received` (received.py), here too: what every handler of a site is given."""

log = logging.getLogger("pleura.site")

M = TypeVar("M", bound=Message)


def new_epoch() -> int:
    """A random sender epoch per process start (63 bits: fits every msgpack reader)."""
    return random.SystemRandom().getrandbits(63)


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
        self.epoch = new_epoch()
        self.rt_priority = rt_priority
        self.freeze_gc = freeze_gc
        self.session: zenoh.Session = None  # type: ignore[assignment]
        self.received_streams = ReceivedStreams()
        """The counters of every key this site's subscriptions receive."""
        self.sim_hold: SimTimeHold | None = None
        """On a lockstep clock: where simulated-time messages wait for their due time."""
        self._publishers: dict[tuple[str, str], Publisher[Any]] = {}
        self._subscriptions: list[Subscription[Any]] = []
        self._declared: list[Any] = []
        self.reports = SettingsAndStatistics(
            name,
            self.keys,
            epoch=self.epoch,
            seed=seed,
            clock_name=self.clock.name,
            parameters=dict(parameters or {}),
            injector=self.injector,
            received_streams=self.received_streams,
            publisher=self.publisher,
            check_rules=self.check_rules_for_clock,
            period_s=stats_period_s,
        )
        """Settings, network settings and link statistics (settings_and_statistics)."""

    # -- lifetime ---------------------------------------------------------------------
    def open(self) -> Site:
        if self.rt_priority:
            make_thread_realtime(self.rt_priority)
        self.session = open_session(self.transport)
        self._declared.append(self.session.liveliness().declare_token(self.keys.alive(self.name)))
        self._declared.extend(self.reports.declare(self.session, self.declare_latest))
        if self.freeze_gc:
            freeze_heap()
        return self

    def close(self) -> None:
        """Stop statistics, undeclare subscriptions (no callback runs after this), close."""
        self.reports.stop()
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

    # -- streams ----------------------------------------------------------------------
    def publisher(self, key: str, cls: type[M], kind: StreamKind | None = None) -> Publisher[M]:
        """The publisher of `cls` on `key` (one per key and schema, so one seq counter),
        with the QoS of the key's stream kind by default."""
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
        return LatestSubscription(self.session, key, cls)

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

    def published_seqs(self) -> dict[str, int]:
        """Last sequence number sent on each of this site's stream keys."""
        return {key: p.seq for (key, _), p in self._publishers.items() if p.seq}

    def received_seq(self, key: str, epoch: int) -> int | None:
        """Highest sequence number from sender `epoch` delivered on `key` (None: not
        subscribed). Delivered means queued for `drain` or handled, so a lockstep cycle
        that waits for it is sure to see the message."""
        return self.received_streams.delivered_seq(key, epoch)

    # -- the lockstep clock -----------------------------------------------------------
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

    def sim_time_ns(self) -> int | None:
        """The simulated time now while a lockstep hold is active (what events carry as
        `sim_time_ns`); None on the wall clock."""
        return self.clock.now_ns() if self.sim_hold is not None else None

    def check_rules_for_clock(self, rules: list[LatencyRule]) -> None:
        """On the lockstep clock only rules on received samples are simulated."""
        outgoing = [r.key_expr for r in rules if r.direction == "out"]
        if self.sim_hold is not None and outgoing:
            raise ValueError(
                f"network rules on sent samples ({', '.join(outgoing)}) are not simulated on "
                "the lockstep clock: give them to the receiving site (direction in)"
            )

    def flush_held(self) -> None:
        """A lockstep hand-off: send what every stream held back (see Publisher.flush)."""
        for publisher in list(self._publishers.values()):
            publisher.flush()

    # -- settings and statistics (settings_and_statistics.py) ---------------------------
    @property
    def extra_statistics(self) -> Callable[[], dict[str, Any]] | None:
        """More LinkStatistics fields (the site's loop figures), asked for at each report."""
        return self.reports.extra_statistics

    @extra_statistics.setter
    def extra_statistics(self, fields: Callable[[], dict[str, Any]] | None) -> None:
        self.reports.extra_statistics = fields

    def publish_settings(self, **parameters: Any) -> SiteSettings:
        """Publish the site's settings with `parameters` merged in (late joiners ask for
        them on `.../settings/{site}/latest`)."""
        return self.reports.publish_settings(**parameters)

    def statistics(self) -> LinkStatistics:
        """The link statistics of the window now ending, as the 1 Hz report sends them."""
        return self.reports.statistics()

    def report_round_trips(
        self, key: str, p50_p99_us: Callable[[], tuple[float, float] | None]
    ) -> None:
        """Round trips this site measures on `key`, reported with that stream's link
        statistics (see SettingsAndStatistics.report_round_trips)."""
        self.reports.report_round_trips(key, p50_p99_us)
