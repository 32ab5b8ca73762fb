"""Per-sample decisions of the injected network model: drop a sample, or release it later.

Pure: no I/O and no clock; arrival times come in, release times go out. One `StreamModel`
holds the state of one key in one direction at one site (a rule matching several keys gives
each key its own model), so streams never disturb each other's random sequences.

What each setting of a `LatencyRule` means (all times per sample, in ms):

- candidate delay X = delay_ms + J, clipped so X >= 0, where J is
  - uniform: J ~ U[-jitter_ms, +jitter_ms] (so delay_ms is the mean while delay_ms >=
    jitter_ms, as `tc netem delay D J` means it), or
  - normal: J ~ N(0, jitter_ms^2) (delay_ms is the mean while delay_ms >> jitter_ms).
- preserve_order=True (default): release_k = max(arrival_k + X_k, release_{k-1}), a FIFO
  link. The delivered delay is then D_k = max(X_k, D_{k-1} - gap_k), NOT X_k: at a constant
  message spacing T its distribution is P(D <= x) = prod_{m>=0} F(x + m T), with F the CDF
  of X (see `ordered_delay_cdf`). It equals F only while the jitter's spread is below the
  spacing (uniform: 2 * jitter_ms < T); at 1 kHz with a few ms of jitter the delivered delay
  has a higher mean and a smaller spread than requested, and samples leave in bunches.
- preserve_order=False: release_k = arrival_k + X_k, D_k = X_k exactly as requested;
  samples overtake each other whenever X_k - X_{k+1} > gap.
- loss_pct: each sample is lost independently with probability loss_pct / 100.
- burst (Gilbert-Elliott): a two-state Markov chain stepped once per sample; in the state it
  is in, the sample is lost with probability loss_good or loss_bad, then the chain moves
  good->bad with p_good_bad or bad->good with p_bad_good. It starts in the good state.
  Stationary P(bad) = p_gb / (p_gb + p_bg); mean stay in bad = 1 / p_bg samples (the mean
  loss burst when loss_bad = 1 and loss_good = 0). loss_pct, when also set, is an
  independent Bernoulli loss on top of the chain.

Lost samples do not take part in ordering. Loss and jitter draw from separate random
streams seeded from (seed, direction, key), and every sample draws its jitter even when lost,
so the same seed and the same arrivals give the same decisions, and adding loss to a run
leaves the delays of the surviving samples unchanged.
"""

from __future__ import annotations

import hashlib
import math
import random

import numpy as np

from schemas.link_statistics import Direction, LatencyRule

_NS_PER_MS = 1_000_000


def stream_seed(seed: int, direction: Direction, key: str, purpose: str) -> int:
    """A stable 128-bit seed per stream and purpose (Python's hash() is salted per process)."""
    text = f"{seed}\x00{direction}\x00{key}\x00{purpose}".encode()
    return int.from_bytes(hashlib.blake2b(text, digest_size=16).digest(), "little")


class GilbertElliottChain:
    """Burst loss: a good/bad Markov chain with a loss probability per state."""

    __slots__ = ("_rng", "bad", "loss_bad", "loss_good", "p_bad_good", "p_good_bad")

    def __init__(
        self,
        p_good_bad: float,
        p_bad_good: float,
        loss_good: float,
        loss_bad: float,
        rng: random.Random,
    ) -> None:
        self.p_good_bad = p_good_bad
        self.p_bad_good = p_bad_good
        self.loss_good = loss_good
        self.loss_bad = loss_bad
        self.bad = False
        self._rng = rng

    def lost(self) -> bool:
        """Whether this sample is lost; then step the chain (two draws per sample)."""
        rng = self._rng
        if self.bad:
            lost = rng.random() < self.loss_bad
            if rng.random() < self.p_bad_good:
                self.bad = False
        else:
            lost = rng.random() < self.loss_good
            if rng.random() < self.p_good_bad:
                self.bad = True
        return lost


class StreamModel:
    """Decisions for the samples of one key in one direction, in arrival order."""

    __slots__ = (
        "_chain",
        "_delay_ns",
        "_jitter_ms",
        "_jitter_rng",
        "_loss_p",
        "_loss_rng",
        "_normal",
        "_preserve",
        "identity",
        "last_release_ns",
        "rule",
    )

    def __init__(
        self,
        rule: LatencyRule,
        seed: int,
        direction: Direction,
        key: str,
        last_release_ns: int | None = None,
    ) -> None:
        self.rule = rule
        self.identity = rule.is_identity()
        self.last_release_ns = last_release_ns
        """Latest release handed out; carried over a rule change so a FIFO stays a FIFO."""
        self._delay_ns = round(rule.delay_ms * _NS_PER_MS)
        self._jitter_ms = rule.jitter_ms
        self._normal = rule.jitter_distribution == "normal"
        self._preserve = rule.preserve_order
        self._loss_p = rule.loss_pct / 100.0
        self._jitter_rng = random.Random(stream_seed(seed, direction, key, "jitter"))
        self._loss_rng = random.Random(stream_seed(seed, direction, key, "loss"))
        self._chain: GilbertElliottChain | None = None
        if rule.burst is not None:
            b = rule.burst
            self._chain = GilbertElliottChain(
                b.p_good_bad,
                b.p_bad_good,
                b.loss_good,
                b.loss_bad,
                random.Random(stream_seed(seed, direction, key, "burst")),
            )

    def candidate_delay_ns(self) -> int:
        """One draw of X (the delay before ordering), in ns, never negative."""
        if self._jitter_ms == 0.0:
            return self._delay_ns
        j = self._jitter_ms
        if self._normal:
            offset_ms = self._jitter_rng.gauss(0.0, j)
        else:
            offset_ms = self._jitter_rng.uniform(-j, j)
        return max(0, self._delay_ns + round(offset_ms * _NS_PER_MS))

    def decide(self, arrival_ns: int) -> int | None:
        """Release time of the sample that arrived at `arrival_ns`, or None to drop it."""
        delay = self.candidate_delay_ns()
        lost = False
        if self._chain is not None and self._chain.lost():
            lost = True
        if self._loss_p > 0.0 and self._loss_rng.random() < self._loss_p:
            lost = True
        if lost:
            return None
        release = arrival_ns + delay
        last = self.last_release_ns
        if last is not None:
            if self._preserve:
                if release < last:
                    release = last
                self.last_release_ns = release
            elif release > last:
                self.last_release_ns = release
        else:
            self.last_release_ns = release
        return release


# -- what the model delivers (documented above, checked by the tests) ----------------------


def candidate_delay_cdf(x_ms: float, rule: LatencyRule) -> float:
    """P(X <= x_ms) for the delay before ordering (clipping at 0 puts mass at x = 0)."""
    if x_ms < 0.0:
        return 0.0
    d, j = rule.delay_ms, rule.jitter_ms
    if j == 0.0:
        return 1.0 if x_ms >= d else 0.0
    if rule.jitter_distribution == "normal":
        return 0.5 * (1.0 + math.erf((x_ms - d) / (j * math.sqrt(2.0))))
    return min(1.0, max(0.0, (x_ms - (d - j)) / (2.0 * j)))


def ordered_delay_cdf(
    x_ms: float, rule: LatencyRule, spacing_ms: float, keep_prob: float = 1.0
) -> float:
    """P(D <= x_ms) for the delivered delay of an order-preserving stream in steady state.

    Messages arrive every `spacing_ms`; each earlier message is present (not lost) with
    probability `keep_prob`, independently (Bernoulli loss). D_k = max over the present
    earlier messages m of (X_{k-m} - m T), hence the product below.
    """
    if spacing_ms <= 0.0:
        raise ValueError("spacing_ms must be positive")
    p = candidate_delay_cdf(x_ms, rule)
    if p == 0.0:
        return 0.0
    top = rule.delay_ms + (
        8.0 * rule.jitter_ms if rule.jitter_distribution == "normal" else rule.jitter_ms
    )
    m = 1
    while x_ms + m * spacing_ms < top:
        f = candidate_delay_cdf(x_ms + m * spacing_ms, rule)
        p *= 1.0 - keep_prob * (1.0 - f)
        m += 1
    return p


def ordered_delay_moments(
    rule: LatencyRule, spacing_ms: float, keep_prob: float = 1.0, step_ms: float = 0.005
) -> tuple[float, float]:
    """Mean and standard deviation (ms) of the delivered delay of an order-preserving
    stream, from `ordered_delay_cdf` (E[D] = integral of 1 - P(D <= x))."""
    spread = 8.0 * rule.jitter_ms if rule.jitter_distribution == "normal" else rule.jitter_ms
    x = np.arange(0.0, rule.delay_ms + spread + step_ms, step_ms)
    survival = 1.0 - np.array([ordered_delay_cdf(v, rule, spacing_ms, keep_prob) for v in x])
    mean = float(np.trapezoid(survival, x))
    second = float(np.trapezoid(2.0 * x * survival, x))
    return mean, math.sqrt(max(0.0, second - mean * mean))


def gilbert_elliott_loss_rate(
    p_good_bad: float, p_bad_good: float, loss_good: float = 0.0, loss_bad: float = 1.0
) -> float:
    """Stationary loss rate of the burst model."""
    total = p_good_bad + p_bad_good
    if total == 0.0:
        return loss_good  # the chain never leaves the good state it starts in
    pi_bad = p_good_bad / total
    return (1.0 - pi_bad) * loss_good + pi_bad * loss_bad
