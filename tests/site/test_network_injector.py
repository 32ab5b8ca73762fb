"""The injector: identity fast path, per-key rules, run-time rule changes, counters."""

from __future__ import annotations

import threading
import time
import tracemalloc

import pytest
from pleura_testing import wait_for

from schemas import LatencyRule
from services.site.delay_line import SteppedDelayLine
from services.site.network_injector import NetworkInjector

MS = 1_000_000
CMD = "pleura/s/leader/cmd"
STATE = "pleura/s/follower/state"


def test_no_rule_delivers_inline_without_a_timer_thread_or_allocation():
    injector = NetworkInjector([LatencyRule(key_expr=STATE, delay_ms=10.0)])
    calls = [0]

    def once() -> None:
        calls[0] += 1

    injector.route(CMD, "in", once, 0)  # resolves the key once
    injector.route(CMD, "out", once, 0)
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    for _ in range(1000):
        injector.route(CMD, "in", once, 0)
        injector.route(CMD, "out", once, 0)
    after = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    assert calls[0] == 2002
    assert after - before < 1000  # nothing kept per sample
    assert injector.scheduler is None  # no rule applied: no thread started
    injector.close()


def test_identity_rule_is_the_fast_path_too():
    injector = NetworkInjector([LatencyRule(delay_ms=0.0)])
    calls = []
    injector.route(CMD, "in", lambda: calls.append(1), 0)
    assert calls == [1] and injector.scheduler is None and injector.delayed == 0


def test_first_matching_rule_per_key_and_direction():
    rules = [
        LatencyRule(key_expr="pleura/*/leader/**", direction="in", delay_ms=5.0),
        LatencyRule(key_expr="pleura/**", direction="in", delay_ms=50.0),
        LatencyRule(key_expr="pleura/**", direction="out", delay_ms=7.0),
    ]
    injector = NetworkInjector(rules)
    assert injector.rule_for(CMD, "in").delay_ms == 5.0
    assert injector.rule_for(STATE, "in").delay_ms == 50.0
    assert injector.rule_for(STATE, "out").delay_ms == 7.0
    assert injector.rule_for("other/key", "in") is None
    with pytest.raises(ValueError):
        injector.set_rules([LatencyRule(key_expr="bad//key")])


def stepped(rules, seed=0):
    line = SteppedDelayLine()
    return NetworkInjector(rules, seed, scheduler=line), line


def test_delay_releases_at_arrival_plus_delay_and_counts():
    injector, line = stepped([LatencyRule(delay_ms=10.0)])
    out: list[int] = []
    for k in range(5):
        injector.route(CMD, "in", lambda k=k: out.append(k), k * MS)
    assert out == [] and injector.delayed == 5
    line.run_until(10 * MS)
    assert out == [0]
    line.run_until(14 * MS)
    assert out == [0, 1, 2, 3, 4]


def test_loss_only_rule_delivers_survivors_inline_and_counts_drops():
    injector, line = stepped([LatencyRule(loss_pct=50.0)], seed=3)
    out: list[int] = []
    for k in range(2000):
        injector.route(CMD, "in", lambda k=k: out.append(k), k * MS)
    assert line.pending == 0  # zero delay: no detour through the timer
    assert len(out) + injector.dropped == 2000
    assert 900 < injector.dropped < 1100


def test_same_seed_same_decisions_through_the_injector():
    rule = LatencyRule(delay_ms=5.0, jitter_ms=3.0, loss_pct=10.0, preserve_order=False)

    def decisions(seed):
        injector, line = stepped([rule], seed)
        out: list[tuple[int, int]] = []
        clock = [0]
        for k in range(500):
            injector.route(CMD, "in", lambda k=k: out.append((k, clock[0])), k * MS)
        for t in range(0, 520 * MS, MS // 10):
            clock[0] = t
            line.run_until(t)
        return out

    assert decisions(1) == decisions(1)
    assert decisions(1) != decisions(2)


def test_rule_change_at_run_time_never_lets_a_sample_overtake_the_backlog():
    injector, line = stepped([LatencyRule(delay_ms=250.0)])
    out: list[int] = []
    injector.route(CMD, "in", lambda: out.append(0), 0)
    injector.set_rules([])  # back to no delay while sample 0 is in flight
    injector.route(CMD, "in", lambda: out.append(1), 1 * MS)
    assert out == []  # 1 waits behind 0
    line.run_until(250 * MS)
    assert out == [0, 1]
    injector.route(CMD, "in", lambda: out.append(2), 300 * MS)
    assert out == [0, 1, 2]  # backlog drained: inline again
    injector.route(CMD, "in", lambda: out.append(3), 301 * MS)
    assert out == [0, 1, 2, 3] and line.pending == 0


def test_rule_change_applies_to_the_next_sample():
    injector, line = stepped([LatencyRule(delay_ms=10.0)])
    released: list[tuple[int, int]] = []
    clock = [0]
    injector.route(CMD, "in", lambda: released.append((0, clock[0])), 0)
    injector.set_rules([LatencyRule(delay_ms=50.0)])
    injector.route(CMD, "in", lambda: released.append((1, clock[0])), MS)
    for t in range(0, 60 * MS, MS):
        clock[0] = t
        line.run_until(t)
    assert released == [(0, 10 * MS), (1, 51 * MS)]
    assert injector.rules[0].delay_ms == 50.0


def test_real_delay_line_and_concurrent_rule_changes():
    injector = NetworkInjector([LatencyRule(delay_ms=2.0, jitter_ms=1.0)], seed=1)
    got: list[int] = []
    lock = threading.Lock()
    stop = threading.Event()

    def flip() -> None:
        while not stop.is_set():
            injector.set_rules([LatencyRule(delay_ms=1.0)])
            injector.set_rules([LatencyRule(delay_ms=2.0, jitter_ms=1.0)])
            injector.set_rules([])

    def send(key: str) -> None:
        for k in range(500):

            def deliver(k=k) -> None:
                with lock:
                    got.append(k)

            injector.route(key, "in", deliver, time.monotonic_ns())
            time.sleep(0.0002)  # the sender's pace (about 5 kHz), not a wait

    threads = [threading.Thread(target=flip)] + [
        threading.Thread(target=send, args=(f"pleura/s/k{i}",)) for i in range(2)
    ]
    for t in threads:
        t.start()
    for t in threads[1:]:
        t.join(10)
    stop.set()
    threads[0].join(10)
    wait_for(lambda: len(got) >= 1000, 2.0)
    injector.close()
    assert len(got) == 1000
