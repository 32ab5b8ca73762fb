"""Injected network effects (delay, jitter, loss) in pleura's own transport layer.

The kernel here has no netem, so delay studies inject delay where samples enter and leave a
site. `route` either delivers at once (no rule, or an identity rule: the fast path) or hands
the delivery to a release timer of its own.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import zenoh

from schemas.link_statistics import Direction, LatencyRule


class NetworkInjector:
    """Per-key, per-direction network model of one site (first matching rule wins)."""

    def __init__(self, rules: list[LatencyRule] | None = None, seed: int = 0) -> None:
        self.seed = seed
        self._lock = threading.Lock()
        self._rules: list[LatencyRule] = []
        self._match_cache: dict[tuple[str, str], LatencyRule | None] = {}
        self.dropped = 0
        self.delayed = 0
        self.set_rules(rules or [])

    @property
    def rules(self) -> list[LatencyRule]:
        return list(self._rules)

    def set_rules(self, rules: list[LatencyRule]) -> None:
        for rule in rules:
            zenoh.KeyExpr(rule.key_expr)  # raises on a malformed key expression
        with self._lock:
            self._rules = list(rules)
            self._match_cache = {}

    def rule_for(self, key: str, direction: Direction) -> LatencyRule | None:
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

    def route(
        self, key: str, direction: Direction, deliver: Callable[[], None], now_ns: int
    ) -> None:
        rule = self.rule_for(key, direction)
        if rule is None or rule.is_identity():
            deliver()
            return
        raise NotImplementedError("delay, jitter and loss: see the delay line")

    def close(self) -> None:
        return None
