"""Connection-quality grades from arrivals on the follower's clock only."""

from __future__ import annotations

import numpy as np

from services.follower.core.connection_quality import (
    ConnectionQualityConfig,
    ConnectionQualityMonitor,
    at_least,
)

MS = 1_000_000


def feed(monitor, times_ns, seqs=None, rtt_ns=None, hold_ns=0):
    """Arrivals at `times_ns`; with `rtt_ns` each echoes a state sent rtt + hold ago."""
    seqs = range(len(times_ns)) if seqs is None else seqs
    for t, seq in zip(times_ns, seqs, strict=True):
        echo = 0 if rtt_ns is None else t - rtt_ns - hold_ns
        monitor.on_command(int(t), int(seq), echo, hold_ns)
    return int(times_ns[-1])


def steady(n=300, period_ns=MS, start=1000 * MS):
    return start + np.arange(n) * period_ns


def test_steady_stream_with_rtt_is_excellent():
    m = ConnectionQualityMonitor()
    now = feed(m, steady(), rtt_ns=2 * MS, hold_ns=300_000)
    stats = m.statistics(now)
    assert stats.quality == "excellent"
    assert stats.rtt_s is not None and abs(stats.rtt_s - 0.002) < 1e-9  # hold time removed


def test_without_rtt_evidence_the_grade_stops_at_good():
    m = ConnectionQualityMonitor()
    assert m.quality(feed(m, steady())) == "good"


def test_a_steady_but_late_stream_is_excellent_when_the_delay_is_configured():
    """200 ms each way: the RTT is 400 ms, the gaps are still 1 ms."""
    times = steady()
    late = ConnectionQualityMonitor(ConnectionQualityConfig(configured_delay_s=0.2))
    assert late.quality(feed(late, times, rtt_ns=400 * MS)) == "excellent"
    unconfigured = ConnectionQualityMonitor()
    assert unconfigured.quality(feed(unconfigured, times, rtt_ns=400 * MS)) == "poor"


def test_jitter_degrades_the_grade_and_configured_jitter_restores_it():
    rng = np.random.default_rng(0)
    times = np.sort(steady() + rng.normal(0, 0.7 * MS, 300).astype(int))
    m = ConnectionQualityMonitor()
    now = feed(m, times, rtt_ns=2 * MS)
    assert m.statistics(now).jitter_s > 5e-4
    assert not at_least(m.quality(now), "excellent")
    tolerant = ConnectionQualityMonitor(ConnectionQualityConfig(configured_jitter_s=0.7e-3))
    assert at_least(tolerant.quality(feed(tolerant, times, rtt_ns=2 * MS)), "good")


def test_loss_is_measured_from_sequence_gaps():
    times, seqs = steady(), np.arange(300)
    keep = np.ones(300, bool)
    keep[::20] = False  # 5 % lost
    m = ConnectionQualityMonitor()
    now = feed(m, times[keep], seqs[keep], rtt_ns=2 * MS)
    stats = m.statistics(now)
    assert abs(stats.loss - 0.05) < 0.01
    assert stats.quality == "fair"
    keep[::5] = False  # 20 %
    m2 = ConnectionQualityMonitor()
    assert m2.quality(feed(m2, times[keep], seqs[keep], rtt_ns=2 * MS)) == "poor"


def test_a_long_gap_in_the_window_and_silence():
    times = np.concatenate([steady(150), steady(150, start=1000 * MS + 162 * MS)])
    m = ConnectionQualityMonitor()
    now = feed(m, times, rtt_ns=2 * MS)
    assert m.statistics(now).max_gap_s > 0.01
    assert m.quality(now) == "fair"
    assert m.quality(now + 15 * MS) == "fair"  # the current silence counts as a gap too
    assert m.quality(now + 30 * MS) == "poor"
    assert m.quality(now + 150 * MS) == "lost"


def test_too_few_samples_cannot_engage_and_reset_forgets():
    m = ConnectionQualityMonitor()
    now = feed(m, steady(10), rtt_ns=2 * MS)
    assert m.quality(now) == "fair"
    now = feed(m, steady(300), rtt_ns=2 * MS)
    assert m.quality(now) == "excellent"
    m.reset()
    assert m.quality(now) == "lost"


def test_old_arrivals_leave_the_window():
    """After a lossy second, a clean 0.2 s window is excellent again."""
    m = ConnectionQualityMonitor()
    lossy = steady(1000)[::3]
    feed(m, lossy, np.arange(1000)[::3], rtt_ns=2 * MS)
    start = int(lossy[-1]) + MS
    now = feed(m, steady(300, start=start), np.arange(1000, 1300), rtt_ns=2 * MS)
    assert m.quality(now) == "excellent"
