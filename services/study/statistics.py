"""Paired comparison of two conditions: the paper's tests plus effect sizes. Pure: no I/O.

- the paired t-test (two-sided) on the differences b − a, with the t-based 95 % CI of the
  mean difference;
- Shapiro–Wilk on the paired differences (the paper's check of normality; needs n ≥ 3);
- Cohen's d_z = mean(d) / sd(d), with a 95 % CI from the noncentral t distribution: t = d_z √n
  follows a noncentral t with n − 1 degrees of freedom and noncentrality δ = d_z √n, so the
  limits are the δ for which the observed t sits at the 97.5 % and 2.5 % quantiles, divided
  by √n (exact under normality; no resampling, so the same data always give the same CI).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def _finite(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(float(x)) else None


def dz_confidence_interval(t: float, n: int, level: float = 0.95) -> tuple[float, float]:
    """CI of d_z from the observed paired t by inverting the noncentral t's cdf."""
    from scipy.optimize import brentq
    from scipy.stats import nct

    df = n - 1
    alpha = 1.0 - level

    def limit(q: float) -> float:
        f = lambda nc: nct.cdf(t, df, nc) - q  # noqa: E731
        lo, hi = t - 10.0, t + 10.0
        while f(lo) < 0:
            lo -= 10.0
        while f(hi) > 0:
            hi += 10.0
        return brentq(f, lo, hi, xtol=1e-10)

    return limit(1 - alpha / 2) / math.sqrt(n), limit(alpha / 2) / math.sqrt(n)


def paired_comparison(a: Sequence[float], b: Sequence[float], level: float = 0.95) -> dict:
    """Condition a (e.g. baseline) against b (e.g. VF), paired element by element.
    Differences are b − a: negative means b is shorter."""
    from scipy import stats

    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError("paired samples must be two 1-D arrays of the same length")
    d = b - a
    n = len(d)
    out: dict = {
        "n": n,
        "mean_a": _finite(a.mean()) if n else None,
        "sd_a": _finite(a.std(ddof=1)) if n > 1 else None,
        "mean_b": _finite(b.mean()) if n else None,
        "sd_b": _finite(b.std(ddof=1)) if n > 1 else None,
        "mean_diff": _finite(d.mean()) if n else None,
        "sd_diff": _finite(d.std(ddof=1)) if n > 1 else None,
        "relative_change": _finite(d.mean() / a.mean()) if n and a.mean() != 0 else None,
        "t": None,
        "df": n - 1 if n > 1 else None,
        "p": None,
        "mean_diff_ci": None,
        "d_z": None,
        "d_z_ci": None,
        "shapiro_w": None,
        "shapiro_p": None,
        "level": level,
    }
    if n < 2:
        return out
    sd = d.std(ddof=1)
    se = sd / math.sqrt(n)
    tq = stats.t.ppf(0.5 + level / 2, n - 1)
    out["mean_diff_ci"] = [float(d.mean() - tq * se), float(d.mean() + tq * se)]
    if sd > 0:
        test = stats.ttest_rel(b, a)
        out["t"], out["p"] = float(test.statistic), float(test.pvalue)
        out["d_z"] = float(d.mean() / sd)
        out["d_z_ci"] = list(dz_confidence_interval(out["t"], n, level))
    if n >= 3 and np.ptp(d) > 0:
        w, p = stats.shapiro(d)
        out["shapiro_w"], out["shapiro_p"] = float(w), float(p)
    return out
