"""Injected network effects (delay, jitter, loss) in pleura's own transport layer.

The kernel here has no netem, so delay studies inject delay where samples enter and leave a
site. `route` runs for every sample in both directions: with no rule, or an identity rule,
it delivers at once after one dict lookup (the fast path, no allocation). Otherwise the
key's `StreamModel` decides (drop, or a release time) and the sample goes to a release
timer of its own (`DelayLine`, started on first use), never to the 1 kHz loop.

Time: `now_ns` is the arrival time the caller measured (CLOCK_MONOTONIC for live sites).
For simulated lockstep time pass `scheduler=SteppedDelayLine()`, route with the simulated
time and call `scheduler.run_until(now)` as the clock advances; the decisions do not depend
on the scheduler, so a seeded run gives the same decisions on either.

On the lockstep clock a site does not route through here at all: its subscriptions ask
`sim_release` for a simulated release time and hold the message (SimTimeHold).

Rule changes at run time (`set_rules`) take effect for the next sample. An order-preserving
stream stays a FIFO across a change: a sample never overtakes one still in flight under the
old rule (a drop from 250 ms to 0 ms therefore drains the 250 ms backlog first). The random
streams of a key restart from the seed at each change.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import zenoh

from schemas.link_statistics import Direction, LatencyRule
from services.site.delay_line import DelayLine, Scheduler
from services.site.network_model import StreamModel

_UNRESOLVED = object()


class _Stream:
    """One key in one direction: its model, in-flight count and counters."""

    __slots__ = ("delayed", "direction", "dropped", "key", "lock", "model", "pending")

    def __init__(self, key: str, direction: Direction, model: StreamModel) -> None:
        self.key = key
        self.direction = direction
        self.model = model
        self.lock = threading.Lock()
        self.pending = 0
        self.dropped = 0
        self.delayed = 0


class _Release:
    """A delayed delivery; counts itself out of its stream once delivered."""

    __slots__ = ("deliver", "stream")

    def __init__(self, stream: _Stream, deliver: Callable[[], None]) -> None:
        self.stream = stream
        self.deliver = deliver

    def __call__(self) -> None:
        try:
            self.deliver()
        finally:
            stream = self.stream
            with stream.lock:
                stream.pending -= 1


class NetworkInjector:
    """Per-key, per-direction network model of one site (first matching rule wins)."""

    def __init__(
        self,
        rules: list[LatencyRule] | None = None,
        seed: int = 0,
        *,
        scheduler: Scheduler | None = None,
    ) -> None:
        self.seed = seed
        self._lock = threading.Lock()
        self._rules: list[LatencyRule] = []
        self._match_cache: dict[tuple[str, str], LatencyRule | None] = {}
        self.routes: dict[str, dict[str, object]] = {"in": {}, "out": {}}
        """Per direction, key -> None when the key passes unchanged, or its stream; a key not
        yet seen is absent. The 1 kHz paths read it without a lock or a call (`unmodelled`
        inlined: `routes[direction].get(key, False) is None`); a rule change replaces it."""
        self._streams: dict[tuple[str, str], _Stream] = {}
        self._scheduler = scheduler
        self._own_scheduler = scheduler is None
        self._closed = False
        self.set_rules(rules or [])

    # -- rules ------------------------------------------------------------------------------
    @property
    def rules(self) -> list[LatencyRule]:
        return list(self._rules)

    def set_rules(self, rules: list[LatencyRule]) -> None:
        """Replace the rules (thread-safe, at run time); the next sample sees them."""
        rules = list(rules)
        for rule in rules:
            try:
                zenoh.KeyExpr(rule.key_expr)
            except zenoh.ZError as exc:
                raise ValueError(f"bad key expression {rule.key_expr!r}: {exc}") from None
        with self._lock:
            self._rules = rules
            self._match_cache = {}
            tables: dict[str, dict[str, object]] = {"in": {}, "out": {}}
            for (direction, key), stream in list(self._streams.items()):
                rule = self._match(key, direction)  # type: ignore[arg-type]
                with stream.lock:
                    stream.model = self._model(rule, direction, key, stream.model)  # type: ignore[arg-type]
                    idle = stream.model.identity and stream.pending == 0
                tables[direction][key] = None if idle else stream
            self.routes = tables

    def rule_for(self, key: str, direction: Direction) -> LatencyRule | None:
        """The first rule of `direction` whose key expression matches `key`, if any."""
        cached = self._match_cache.get((key, direction), False)
        if cached is not False:
            return cached  # type: ignore[return-value]
        with self._lock:
            return self._match(key, direction)

    def _match(self, key: str, direction: Direction) -> LatencyRule | None:
        """rule_for with the lock held."""
        cached = self._match_cache.get((key, direction), False)
        if cached is not False:
            return cached  # type: ignore[return-value]
        found = None
        ke = zenoh.KeyExpr(key)
        for rule in self._rules:
            if rule.direction == direction and zenoh.KeyExpr(rule.key_expr).intersects(ke):
                found = rule
                break
        self._match_cache[(key, direction)] = found
        return found

    def _model(
        self,
        rule: LatencyRule | None,
        direction: Direction,
        key: str,
        previous: StreamModel | None = None,
    ) -> StreamModel:
        if rule is None:
            rule = LatencyRule(key_expr=key, direction=direction)
        last = previous.last_release_ns if previous is not None else None
        return StreamModel(rule, self.seed, direction, key, last_release_ns=last)

    def _resolve(self, key: str, direction: Direction) -> _Stream | None:
        with self._lock:
            table = self.routes[direction]
            found = table.get(key, _UNRESOLVED)
            if found is not _UNRESOLVED:
                return found  # type: ignore[return-value]
            rule = self._match(key, direction)
            if rule is None or rule.is_identity() or self._closed:
                table[key] = None
                return None
            stream = self._streams.get((direction, key))
            if stream is None:
                stream = _Stream(key, direction, self._model(rule, direction, key))
                self._streams[(direction, key)] = stream
            else:  # keep its counters and its FIFO state
                with stream.lock:
                    stream.model = self._model(rule, direction, key, stream.model)
            table[key] = stream
            return stream

    # -- samples ----------------------------------------------------------------------------
    def unmodelled(self, key: str, direction: Direction) -> bool:
        """True when `key` is known to pass unchanged (no rule, or an identity rule that has
        drained): the caller may deliver at once without building a callback for `route`."""
        return self.routes[direction].get(key, _UNRESOLVED) is None

    def route(
        self, key: str, direction: Direction, deliver: Callable[[], None], now_ns: int
    ) -> None:
        """Deliver now, later (delay line) or never (dropped), as the key's rule says."""
        stream = self._stream(key, direction)
        if stream is None:
            deliver()
            return
        self._route_modelled(stream, deliver, now_ns)

    def sim_release(self, key: str, direction: Direction, sent_ns: int) -> int | None:
        """Simulated time (lockstep): when the key's model releases a sample sent at
        `sent_ns` (itself when unmodelled), or None when it drops it. Nothing is scheduled:
        the caller holds the sample until its clock gets there (see SimTimeHold). Called in
        each key's arrival order, so a seeded run decides the same on every run."""
        stream = self._stream(key, direction)
        if stream is None:
            return sent_ns
        with stream.lock:
            release = stream.model.decide(sent_ns)
            if release is None:
                stream.dropped += 1
            elif release > sent_ns:
                stream.delayed += 1
        return release

    def _stream(self, key: str, direction: Direction) -> _Stream | None:
        """The key's modelled stream, or None when it passes unchanged."""
        found = self.routes[direction].get(key, _UNRESOLVED)
        if found is _UNRESOLVED:
            return self._resolve(key, direction)
        return found  # type: ignore[return-value]

    def _route_modelled(self, stream: _Stream, deliver: Callable[[], None], now_ns: int) -> None:
        # Fetch (or start) the timer before taking the stream lock: lock order is always
        # injector -> stream -> scheduler.
        scheduler = self._scheduler or self._start_scheduler()
        with stream.lock:
            if stream.model.identity and stream.pending == 0:
                # An identity rule whose backlog has drained: back to the fast path.
                self.routes[stream.direction][stream.key] = None
                inline = True
            else:
                release = stream.model.decide(now_ns)
                if release is None:
                    stream.dropped += 1
                    return
                inline = release <= now_ns and stream.pending == 0
                if not inline:
                    if scheduler is None:  # closed
                        inline = True
                    else:
                        stream.pending += 1
                        stream.delayed += 1
                        scheduler.schedule(release, _Release(stream, deliver))
        if inline:
            deliver()

    def _start_scheduler(self) -> Scheduler | None:
        with self._lock:
            if self._scheduler is None and not self._closed:
                self._scheduler = DelayLine()
            return self._scheduler

    # -- figures and lifetime ---------------------------------------------------------------
    @property
    def dropped(self) -> int:
        """Samples dropped by the loss model since the site started."""
        return sum(s.dropped for s in list(self._streams.values()))

    @property
    def delayed(self) -> int:
        """Samples handed to the release timer since the site started."""
        return sum(s.delayed for s in list(self._streams.values()))

    @property
    def scheduler(self) -> Scheduler | None:
        return self._scheduler

    def close(self) -> None:
        """Stop the release timer (samples still in flight are discarded)."""
        with self._lock:
            self._closed = True
            scheduler = self._scheduler
            self._scheduler = None
        if scheduler is not None and self._own_scheduler:
            scheduler.close()
