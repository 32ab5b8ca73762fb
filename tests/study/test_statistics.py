"""The paired statistics against scipy on fixed data and on constructed cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from services.study.statistics import dz_confidence_interval, paired_comparison

BASELINE = [390.0, 455.2, 301.7, 488.0, 342.9, 366.1]
VF = [300.4, 350.0, 280.2, 340.8, 250.1, 336.5]


def test_t_p_and_shapiro_match_scipy():
    c = paired_comparison(BASELINE, VF)
    t = stats.ttest_rel(VF, BASELINE)
    d = np.subtract(VF, BASELINE)
    w, pw = stats.shapiro(d)
    assert c["n"] == 6 and c["df"] == 5
    assert c["t"] == pytest.approx(t.statistic) and c["p"] == pytest.approx(t.pvalue)
    assert c["shapiro_w"] == pytest.approx(w) and c["shapiro_p"] == pytest.approx(pw)
    assert c["mean_diff"] == pytest.approx(d.mean())
    assert c["relative_change"] == pytest.approx(d.mean() / np.mean(BASELINE))


def test_mean_difference_ci_is_t_based():
    c = paired_comparison(BASELINE, VF)
    d = np.subtract(VF, BASELINE)
    half = stats.t.ppf(0.975, 5) * d.std(ddof=1) / math.sqrt(6)
    assert c["mean_diff_ci"] == pytest.approx([d.mean() - half, d.mean() + half])


def test_dz_on_a_constructed_case():
    # differences -1, 0, 1, 2 around a mean 0.5 with sd sqrt(5/3): d_z = 0.5 / 1.29099
    a = [10.0, 10.0, 10.0, 10.0]
    b = [9.0, 10.0, 11.0, 12.0]
    c = paired_comparison(a, b)
    assert c["d_z"] == pytest.approx(0.5 / math.sqrt(5 / 3))
    assert c["t"] == pytest.approx(c["d_z"] * 2.0)  # t = d_z sqrt(n)
    lo, hi = c["d_z_ci"]
    assert lo < c["d_z"] < hi


def test_dz_ci_inverts_the_noncentral_t():
    lo, hi = dz_confidence_interval(3.0, 10)
    assert stats.nct.cdf(3.0, 9, lo * math.sqrt(10)) == pytest.approx(0.975, abs=1e-8)
    assert stats.nct.cdf(3.0, 9, hi * math.sqrt(10)) == pytest.approx(0.025, abs=1e-8)
    # t = 0 is symmetric
    lo0, hi0 = dz_confidence_interval(0.0, 8)
    assert lo0 == pytest.approx(-hi0)


def test_too_few_pairs_give_none_not_nan():
    one = paired_comparison([5.0], [4.0])
    assert one["t"] is None and one["p"] is None and one["shapiro_w"] is None
    two = paired_comparison([5.0, 6.0], [4.0, 4.5])
    assert two["t"] is not None and two["shapiro_w"] is None  # Shapiro needs n >= 3
    same = paired_comparison([5.0, 6.0, 7.0], [5.0, 6.0, 7.0])
    assert same["t"] is None and same["mean_diff"] == 0.0


def test_unpaired_input_is_refused():
    with pytest.raises(ValueError):
        paired_comparison([1.0, 2.0], [1.0])
