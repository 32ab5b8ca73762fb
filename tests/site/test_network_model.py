"""The network model delivers the statistics it documents (pure, seeded, no clock)."""

from __future__ import annotations

import numpy as np
import pytest

from schemas import GilbertElliott, LatencyRule
from services.site.network_model import (
    StreamModel,
    candidate_delay_cdf,
    gilbert_elliott_loss_rate,
    ordered_delay_cdf,
    ordered_delay_moments,
)

MS = 1_000_000


def run(rule: LatencyRule, n: int, spacing_ms: float, seed: int = 1, key: str = "pleura/s/k"):
    """Decisions for n arrivals every spacing_ms: (arrivals, releases with -1 for drops)."""
    model = StreamModel(rule, seed, rule.direction, key)
    arrivals = (np.arange(n) * spacing_ms * MS).astype(np.int64) + 10**12
    releases = np.array(
        [(-1 if (r := model.decide(int(a))) is None else r) for a in arrivals], dtype=np.int64
    )
    return arrivals, releases


def delays_ms(arrivals: np.ndarray, releases: np.ndarray) -> np.ndarray:
    kept = releases >= 0
    return (releases[kept] - arrivals[kept]) / MS


def ks_distance(samples: np.ndarray, cdf) -> float:
    """Kolmogorov-Smirnov distance between the samples and a CDF (handles atoms)."""
    x = np.sort(samples)
    n = len(x)
    f = np.array([cdf(v) for v in x])
    upper = np.arange(1, n + 1) / n
    lower = np.arange(0, n) / n
    return float(max(np.max(np.abs(upper - f)), np.max(np.abs(f - lower))))


def test_constant_delay_is_exact_and_keeps_every_sample():
    rule = LatencyRule(delay_ms=50.0)
    arrivals, releases = run(rule, 5000, 1.0)
    assert (releases - arrivals == 50 * MS).all()


def test_uniform_jitter_without_ordering_effect_has_requested_mean_and_spread():
    # Spacing 20 ms > 2 * jitter: order preservation never binds, D = X ~ U[45, 55].
    rule = LatencyRule(delay_ms=50.0, jitter_ms=5.0, jitter_distribution="uniform")
    d = delays_ms(*run(rule, 20000, 20.0))
    assert d.min() >= 45.0 and d.max() <= 55.0
    assert abs(d.mean() - 50.0) < 0.05
    assert abs(d.std() - 5.0 / np.sqrt(3.0)) < 0.05
    assert ks_distance(d, lambda x: candidate_delay_cdf(x, rule)) < 0.015


def test_normal_jitter_has_requested_mean_and_sigma():
    rule = LatencyRule(delay_ms=50.0, jitter_ms=5.0, jitter_distribution="normal")
    d = delays_ms(*run(rule, 20000, 100.0))  # spacing >> jitter: no ordering effect
    assert abs(d.mean() - 50.0) < 0.15
    assert abs(d.std() - 5.0) < 0.1
    assert ks_distance(d, lambda x: candidate_delay_cdf(x, rule)) < 0.015


def test_jitter_is_clipped_at_zero_total_delay():
    rule = LatencyRule(delay_ms=0.0, jitter_ms=2.0, preserve_order=False)
    d = delays_ms(*run(rule, 20000, 10.0))
    assert d.min() == 0.0
    assert abs(np.mean(d == 0.0) - 0.5) < 0.02  # half the uniform draws fall below zero


def test_order_is_preserved_by_default_and_changes_the_distribution_as_documented():
    # 1 kHz with 5 ms uniform jitter: the FIFO binds. D follows prod_m F(x + m T).
    rule = LatencyRule(delay_ms=50.0, jitter_ms=5.0)
    arrivals, releases = run(rule, 30000, 1.0)
    assert (np.diff(releases) >= 0).all()
    d = delays_ms(arrivals, releases)
    assert ks_distance(d, lambda x: ordered_delay_cdf(x, rule, 1.0)) < 0.02
    # ... and it is measurably not the requested U[45, 55]: higher mean, smaller spread.
    assert ks_distance(d, lambda x: candidate_delay_cdf(x, rule)) > 0.3
    mean, std = ordered_delay_moments(rule, 1.0)
    assert mean == pytest.approx(51.87, abs=0.01) and std == pytest.approx(1.72, abs=0.01)
    assert abs(d.mean() - mean) < 0.05
    assert abs(d.std() - std) < 0.05


def test_ordered_normal_jitter_matches_documented_distribution():
    rule = LatencyRule(delay_ms=20.0, jitter_ms=2.0, jitter_distribution="normal")
    arrivals, releases = run(rule, 30000, 1.0)
    assert (np.diff(releases) >= 0).all()
    d = delays_ms(arrivals, releases)
    assert ks_distance(d, lambda x: ordered_delay_cdf(x, rule, 1.0)) < 0.02


def test_ordered_distribution_with_loss_matches_documented_distribution():
    rule = LatencyRule(delay_ms=20.0, jitter_ms=3.0, loss_pct=30.0)
    arrivals, releases = run(rule, 30000, 1.0)
    d = delays_ms(arrivals, releases)
    assert ks_distance(d, lambda x: ordered_delay_cdf(x, rule, 1.0, keep_prob=0.7)) < 0.02


def test_reordering_when_asked_keeps_the_requested_distribution():
    rule = LatencyRule(delay_ms=50.0, jitter_ms=5.0, preserve_order=False)
    arrivals, releases = run(rule, 20000, 1.0)
    inversions = np.mean(np.diff(releases) < 0)
    assert inversions > 0.3  # 1 ms spacing, 10 ms spread: neighbours swap often
    d = delays_ms(arrivals, releases)
    assert abs(d.mean() - 50.0) < 0.1
    assert ks_distance(d, lambda x: candidate_delay_cdf(x, rule)) < 0.015


def test_small_jitter_below_spacing_is_not_affected_by_ordering():
    rule = LatencyRule(delay_ms=10.0, jitter_ms=0.4)  # 2 * 0.4 ms < 1 ms spacing
    d = delays_ms(*run(rule, 20000, 1.0))
    assert ks_distance(d, lambda x: candidate_delay_cdf(x, rule)) < 0.015


@pytest.mark.parametrize("loss_pct", [1.0, 10.0, 50.0])
def test_bernoulli_loss_rate(loss_pct):
    n = 50000
    rule = LatencyRule(loss_pct=loss_pct)
    _, releases = run(rule, n, 1.0)
    p = loss_pct / 100
    rate = np.mean(releases < 0)
    assert abs(rate - p) < 4 * np.sqrt(p * (1 - p) / n)
    # independent: a loss does not make the next one likelier
    lost = releases < 0
    after_loss = np.mean(lost[1:][lost[:-1]])
    assert abs(after_loss - p) < 5 * np.sqrt(p * (1 - p) / max(1, lost[:-1].sum()))


def burst_lengths(lost: np.ndarray) -> np.ndarray:
    edges = np.diff(np.concatenate([[0], lost.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return ends - starts


def test_gilbert_elliott_burst_lengths_and_stationary_loss():
    p_gb, p_bg = 0.01, 0.25
    rule = LatencyRule(burst=GilbertElliott(p_good_bad=p_gb, p_bad_good=p_bg))
    n = 200000
    _, releases = run(rule, n, 1.0)
    lost = releases < 0
    expected = gilbert_elliott_loss_rate(p_gb, p_bg)
    assert expected == pytest.approx(p_gb / (p_gb + p_bg))
    assert abs(lost.mean() - expected) < 0.15 * expected
    lengths = burst_lengths(lost)
    assert abs(lengths.mean() - 1 / p_bg) < 0.1 / p_bg
    # geometric burst lengths: P(L = 1) = p_bg
    assert abs(np.mean(lengths == 1) - p_bg) < 0.04
    # bursty, unlike Bernoulli loss at the same rate
    assert np.mean(lost[1:][lost[:-1]]) > 0.7


def test_gilbert_elliott_with_partial_loss_per_state():
    ge = GilbertElliott(p_good_bad=0.05, p_bad_good=0.2, loss_good=0.01, loss_bad=0.5)
    _, releases = run(LatencyRule(burst=ge), 200000, 1.0)
    expected = gilbert_elliott_loss_rate(0.05, 0.2, 0.01, 0.5)
    assert abs(np.mean(releases < 0) - expected) < 0.1 * expected


def test_same_seed_same_decisions_other_seed_other_decisions():
    rule = LatencyRule(
        delay_ms=20.0,
        jitter_ms=4.0,
        loss_pct=5.0,
        burst=GilbertElliott(p_good_bad=0.01, p_bad_good=0.3),
    )
    _, a = run(rule, 5000, 1.0, seed=7)
    _, b = run(rule, 5000, 1.0, seed=7)
    _, c = run(rule, 5000, 1.0, seed=8)
    _, other_key = run(rule, 5000, 1.0, seed=7, key="pleura/s/other")
    assert (a == b).all()
    assert not (a == c).all()
    assert not (a == other_key).all()


def test_adding_loss_leaves_the_delays_of_surviving_samples_unchanged():
    base = LatencyRule(delay_ms=20.0, jitter_ms=4.0, preserve_order=False)
    lossy = base.model_copy(update={"loss_pct": 20.0})
    _, a = run(base, 5000, 1.0)
    _, b = run(lossy, 5000, 1.0)
    kept = b >= 0
    assert 0.7 < kept.mean() < 0.9
    assert (a[kept] == b[kept]).all()


def test_order_preserved_across_a_rule_change():
    arrival = 10**12
    slow = StreamModel(LatencyRule(delay_ms=250.0), 0, "in", "k")
    first = slow.decide(arrival)
    fast = StreamModel(
        LatencyRule(delay_ms=0.0), 0, "in", "k", last_release_ns=slow.last_release_ns
    )
    assert fast.decide(arrival + MS) == first  # waits for the backlog, never overtakes
    assert fast.decide(arrival + 300 * MS) == arrival + 300 * MS


@pytest.mark.parametrize(
    ("dist", "jitter", "mean", "std"),
    [("uniform", 0.4, 50.0, 0.23), ("uniform", 5.0, 51.87, 1.72), ("normal", 5.0, 54.51, 3.19)],
)
def test_documented_table_of_delivered_delay_at_1khz(dist, jitter, mean, std):
    """The figures docs/network.md quotes for 50 ms delay at 1 kHz with order preserved."""
    rule = LatencyRule(delay_ms=50.0, jitter_ms=jitter, jitter_distribution=dist)
    assert ordered_delay_moments(rule, 1.0) == pytest.approx((mean, std), abs=0.01)
    d = delays_ms(*run(rule, 40000, 1.0))
    assert abs(d.mean() - mean) < 0.1 and abs(d.std() - std) < 0.1
