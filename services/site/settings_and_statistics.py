"""What a site says about itself: its settings, its network settings, its link statistics.

Late joiners (a recorder, a restarted GUI) must always get a site's settings: they are
published when they change and answered on `.../settings/{site}/latest`. The injected
network model's settings likewise (`.../net/{site}/settings`, answered on `.../latest`, and
once a second, so a recording always holds the rules in force), and the model can be changed
at run time on `.../net/{site}/control` (network_control). Link statistics (every received
key's counters, the injected drops and delays, and whatever the site's loop adds) go out
once a second on `.../net/{site}/stats`.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import zenoh

from schemas import (
    LatencyRule,
    LinkStatistics,
    Message,
    NetworkSettings,
    SessionKeys,
    SiteSettings,
    encode,
    encoding_for,
)
from services import __version__
from services.site.network_control import answer_network_query
from services.site.network_injector import NetworkInjector
from services.site.publisher import Publisher
from services.site.qos import StreamKind
from services.site.stream_counters import ReceivedStreams

log = logging.getLogger("pleura.site")

PublisherOf = Callable[[str, type[Any], StreamKind], Publisher[Any]]
"""`Site.publisher`: the one publisher of a schema on a key."""
DeclareLatest = Callable[[str, Callable[[], Message | None]], None]
"""`Site.declare_latest`: answer a `latest` query with what a callable returns."""


class SettingsAndStatistics:
    """A site's settings, network settings and link statistics (one per Site)."""

    def __init__(
        self,
        name: str,
        keys: SessionKeys,
        *,
        epoch: int,
        seed: int,
        clock_name: str,
        parameters: dict[str, Any],
        injector: NetworkInjector,
        received_streams: ReceivedStreams,
        publisher: PublisherOf,
        check_rules: Callable[[list[LatencyRule]], None],
        period_s: float,
    ) -> None:
        self.name = name
        self.keys = keys
        self.epoch = epoch
        self.seed = seed
        self.clock_name = clock_name
        self.parameters = parameters
        self.injector = injector
        self.received_streams = received_streams
        self.period_s = period_s
        self.extra_statistics: Callable[[], dict[str, Any]] | None = None
        """More LinkStatistics fields (a site's loop figures), asked for at each report."""
        self._round_trips: dict[str, Callable[[], tuple[float, float] | None]] = {}
        self._publisher = publisher
        self._check_rules = check_rules
        self._settings: SiteSettings | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def declare(self, session: zenoh.Session, declare_latest: DeclareLatest) -> list[Any]:
        """Declare the queryables (settings, network control; `declare_latest` answers the
        network settings), publish the settings and start the statistics; returns what to
        keep declared."""
        declared = [
            session.declare_queryable(self.keys.settings_latest(self.name), self._answer_settings),
            session.declare_queryable(self.keys.net_control(self.name), self._answer_net),
        ]
        declare_latest(self.keys.net_settings_latest(self.name), self.network_settings)
        self.publish_settings()
        if self.period_s > 0:
            self._thread = threading.Thread(
                target=self._statistics_loop, name=f"{self.name}-stats", daemon=True
            )
            self._thread.start()
        return declared

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    # -- settings -------------------------------------------------------------------------
    def publish_settings(self, **parameters: Any) -> SiteSettings:
        """Publish the site's settings with `parameters` merged in, and its network's."""
        self.parameters.update(parameters)
        publisher = self._publisher(self.keys.settings(self.name), SiteSettings, StreamKind.EVENT)
        self._settings = publisher.publish(
            site=self.name,
            session=self.keys.session,
            software_version=__version__,
            seed=self.seed,
            clock=self.clock_name,
            parameters=self.parameters,
        )
        self.publish_network_settings()
        return self._settings

    def network_settings(self) -> NetworkSettings:
        """The injected network model's settings in force (unstamped: an answer)."""
        return NetworkSettings(
            epoch=self.epoch,
            seq=0,
            send_time_ns=time.monotonic_ns(),
            site=self.name,
            seed=self.injector.seed,
            rules=self.injector.rules,
        )

    def publish_network_settings(self) -> None:
        publisher = self._publisher(
            self.keys.net_settings(self.name), NetworkSettings, StreamKind.EVENT
        )
        publisher.publish(site=self.name, seed=self.injector.seed, rules=self.injector.rules)

    def _answer_settings(self, query: zenoh.Query) -> None:
        if self._settings is not None:
            _reply(query, self.keys.settings_latest(self.name), self._settings)

    def _answer_net(self, query: zenoh.Query) -> None:
        answer_network_query(
            query,
            self.keys.net_control(self.name),
            self.injector,
            check_rules=self._check_rules,
            settings=self.network_settings,
            changed=self.publish_network_settings,
        )

    # -- statistics -----------------------------------------------------------------------
    def report_round_trips(self, key: str, p50_p99_us: Callable[[], tuple[float, float] | None]):
        """Report the round trips a site measures on a received stream (the leader's, from
        the follower's echo of its commands) with that stream's statistics:
        `p50_p99_us()` is asked at each report (None: no round trip yet)."""
        self._round_trips[key] = p50_p99_us

    def statistics(self) -> LinkStatistics:
        """The link statistics of the window now ending (unstamped: as reported)."""
        extra = self.extra_statistics() if self.extra_statistics else {}
        streams = self.received_streams.snapshot(self.period_s)
        for i, stream in enumerate(streams):
            measured = self._round_trips.get(stream.key)
            rtt = measured() if measured is not None else None
            if rtt is not None:
                update = {"rtt_us_p50": float(rtt[0]), "rtt_us_p99": float(rtt[1])}
                streams[i] = stream.model_copy(update=update)
        return LinkStatistics(
            epoch=self.epoch,
            seq=0,
            send_time_ns=time.monotonic_ns(),
            site=self.name,
            window_s=self.period_s,
            streams=streams,
            injected_dropped=self.injector.dropped,
            injected_delayed=self.injector.delayed,
            **extra,
        )

    def _statistics_loop(self) -> None:
        publisher = self._publisher(
            self.keys.net_stats(self.name), LinkStatistics, StreamKind.TELEMETRY
        )
        while not self._stop.wait(self.period_s):
            try:
                self.publish_network_settings()  # the settings in force, 1 Hz, for recordings
                publisher.publish(self.statistics())
            except Exception:  # statistics must never take a site down
                log.exception("link statistics failed")


def _reply(query: zenoh.Query, key: str, message: Message) -> None:
    query.reply(key, encode(message), encoding=zenoh.Encoding(encoding_for(type(message))))
