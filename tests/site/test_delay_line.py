"""The release timer delivers on time, in order, survives bad callables and stops cleanly."""

from __future__ import annotations

import logging
import threading
import time

import numpy as np
from pleura_testing import observe_for, wait_for

from services.site.delay_line import (
    RT_PRIORITY_ENV,
    DelayLine,
    SteppedDelayLine,
    default_rt_priority,
)

MS = 1_000_000


def test_releases_on_time_at_1khz_without_burning_a_core():
    line = DelayLine()
    lateness: list[int] = []
    try:
        # Warm the wake-up estimate, then 1 kHz releases 10 ms after "arrival".
        t0 = time.monotonic_ns() + 20 * MS
        n = 1500
        for k in range(n):
            release = t0 + k * MS + 10 * MS

            def deliver(release=release):
                lateness.append(time.monotonic_ns() - release)

            line.schedule(release, deliver)
        wall0, proc0 = time.monotonic(), time.process_time()
        wait_for(lambda: len(lateness) >= n, 5.0, 0.05)
        wall, proc = time.monotonic() - wall0, time.process_time() - proc0
    finally:
        line.close()
    assert len(lateness) == n
    late_us = np.array(lateness) / 1e3
    assert late_us.min() >= 0.0  # never early
    assert np.percentile(late_us, 50) < 100.0
    # p95, not p99: on a shared machine another process holding the CPU (or a thread holding
    # the GIL) delays a few wake-ups by ms; the p99 target is `pleura bench latency`'s.
    assert np.percentile(late_us, 95) < 500.0
    # Sleeping, not spinning: well under half a core for 1 kHz releases.
    assert proc / wall < 0.5, f"delay line used {100 * proc / wall:.0f}% of a core"
    assert line.lateness_us((95.0,))[0] < 500.0


def test_same_release_time_keeps_schedule_order_and_batches():
    line = DelayLine()
    out: list[int] = []
    done = threading.Event()
    try:
        release = time.monotonic_ns() + 30 * MS
        for i in range(100):
            line.schedule(release, lambda i=i: out.append(i))
        line.schedule(release, done.set)
        # an earlier item scheduled later still goes first
        line.schedule(release - 10 * MS, lambda: out.append(-1))
        assert done.wait(2.0)
    finally:
        line.close()
    assert out == [-1, *range(100)]


def test_exception_in_deliver_is_logged_and_the_thread_goes_on(caplog):
    line = DelayLine()
    done = threading.Event()

    def bad() -> None:
        raise RuntimeError("boom")

    try:
        with caplog.at_level(logging.ERROR, logger="pleura.net"):
            now = time.monotonic_ns()
            line.schedule(now + MS, bad)
            line.schedule(now + 2 * MS, done.set)
            assert done.wait(2.0)
    finally:
        line.close()
    assert line.failed == 1 and line.delivered == 2
    assert "boom" in caplog.text


def test_close_discards_pending_and_stops_the_thread():
    line = DelayLine()
    called = []
    line.schedule(time.monotonic_ns() + 10_000 * MS, lambda: called.append(1))
    t0 = time.monotonic()
    line.close()
    assert time.monotonic() - t0 < 1.0
    assert not line.running
    assert line.discarded == 1 and called == []
    line.schedule(time.monotonic_ns(), lambda: called.append(2))  # after close: discarded
    observe_for(0.01)  # a window in which a line still running would deliver it
    assert called == [] and line.discarded == 2


def test_close_from_inside_a_delivery_does_not_deadlock():
    line = DelayLine()
    done = threading.Event()

    def closer() -> None:
        line.close()
        done.set()

    line.schedule(time.monotonic_ns(), closer)
    assert done.wait(2.0)
    assert wait_for(lambda: not line.running, 1.0)


def test_stepped_delay_line_releases_only_when_told():
    line = SteppedDelayLine()
    out: list[str] = []
    line.schedule(30, lambda: out.append("c"))
    line.schedule(10, lambda: out.append("a"))
    line.schedule(10, lambda: out.append("b"))
    assert line.next_release_ns() == 10
    assert line.run_until(9) == 0 and out == []
    assert line.run_until(10) == 2 and out == ["a", "b"]
    assert line.run_until(100) == 1 and out == ["a", "b", "c"]
    line.close()


def test_real_time_priority_is_asked_for_only_when_wanted(monkeypatch):
    monkeypatch.setenv(RT_PRIORITY_ENV, "0")
    assert default_rt_priority() == 0
    line = DelayLine()
    assert line.rt_priority == 0 and line.realtime is False
    line.close()
    monkeypatch.setenv(RT_PRIORITY_ENV, "off")
    assert default_rt_priority() == 0
    monkeypatch.setenv(RT_PRIORITY_ENV, "20")
    assert default_rt_priority() == 20
    monkeypatch.delenv(RT_PRIORITY_ENV)
    assert default_rt_priority() == 10
    line = DelayLine(rt_priority=5)  # granted or not, it releases (normal priority otherwise)
    done = threading.Event()
    line.schedule(time.monotonic_ns(), done.set)
    assert done.wait(2.0)
    line.close()
