"""Report statistics with known answers: bootstrap intervals, paired differences and their
Wilcoxon p-values, Wilson intervals, relative reductions, the verdict rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bctoolkit.experiments import stats


def _wilson_by_hand(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """(p + z²/2n ± z √(p(1-p)/n + z²/4n²)) / (1 + z²/n)."""
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return c - h, c + h


@pytest.mark.parametrize("k, n", [(8, 10), (0, 5), (5, 5), (37, 50)])
def test_wilson_interval_matches_the_formula(k, n):
    assert stats.wilson_interval(k, n) == pytest.approx(_wilson_by_hand(k, n), abs=1e-12)


def test_wilson_interval_known_value_and_empty():
    lo, hi = stats.wilson_interval(8, 10)
    assert (lo, hi) == pytest.approx((0.49016, 0.94332), abs=1e-5)
    assert stats.wilson_interval(0, 0) is None


def test_constant_paired_shift_gives_a_degenerate_interval_at_the_shift():
    rng = np.random.default_rng(1)
    b = rng.lognormal(size=40)
    d = stats.paired_difference(b - 0.75, b, np.random.default_rng(0))
    assert d["mean"] == pytest.approx(-0.75) and d["median"] == pytest.approx(-0.75)
    assert d["ci"] == pytest.approx((-0.75, -0.75), abs=1e-12)
    assert d["n"] == 40 and d["p"] < 1e-6  # all 40 differences negative
    assert stats.verdict(d["ci"]) == "a"


def test_no_difference_gives_p_one_and_no_verdict():
    x = [1.0, 2.0, 3.0]
    d = stats.paired_difference(x, x, np.random.default_rng(0))
    assert d["mean"] == 0.0 and d["ci"] == (0.0, 0.0) and d["p"] == 1.0
    assert stats.verdict(d["ci"]) == "none"


def test_paired_difference_drops_missing_pairs_and_checks_lengths():
    d = stats.paired_difference([1.0, None, 3.0, float("nan")], [0.0, 1.0, 1.0, 1.0],
                                np.random.default_rng(0))
    assert d["n"] == 2 and d["mean"] == pytest.approx(1.5)
    with pytest.raises(ValueError, match="differ in length"):
        stats.paired_difference([1.0], [1.0, 2.0], np.random.default_rng(0))


def test_wilcoxon_p_of_a_small_sample_is_the_exact_one():
    # 5 positive differences of distinct sizes: exact two-sided p = 2 / 2^5
    d = stats.paired_difference([1.0, 2.0, 3.0, 4.0, 5.0], [0.0] * 5, np.random.default_rng(0))
    assert d["p"] == pytest.approx(2 / 32)


def test_mean_ci_covers_the_mean_and_is_reproducible():
    x = np.random.default_rng(3).normal(10.0, 2.0, size=200)
    a = stats.mean_ci(x, np.random.default_rng(5))
    b = stats.mean_ci(x, np.random.default_rng(5))
    assert a == b
    lo, hi = a["ci"]
    assert lo < a["mean"] < hi
    # the half width is close to 1.96 standard errors
    assert (hi - lo) / 2 == pytest.approx(1.96 * x.std(ddof=1) / math.sqrt(x.size), rel=0.15)


def test_mean_ci_edge_cases():
    assert stats.mean_ci([], np.random.default_rng(0)) == {"mean": None, "ci": None, "n": 0}
    assert stats.mean_ci([2.0], np.random.default_rng(0)) == {"mean": 2.0, "ci": None, "n": 1}
    assert stats.mean_ci([2.0, 2.0, None], np.random.default_rng(0))["ci"] == (2.0, 2.0)
    assert stats.median([3.0, None, 1.0, 2.0]) == 2.0 and stats.median([]) is None


def test_stat_rng_depends_on_seed_and_labels_only():
    a = stats.stat_rng(0, "BC-IG", "rect").random(3)
    assert np.array_equal(a, stats.stat_rng(0, "BC-IG", "rect").random(3))
    assert not np.array_equal(a, stats.stat_rng(1, "BC-IG", "rect").random(3))
    assert not np.array_equal(a, stats.stat_rng(0, "BC-IG", "arch").random(3))


def test_verdict_rule():
    assert stats.verdict((-2.0, -0.1)) == "a"
    assert stats.verdict((0.1, 2.0)) == "b"
    assert stats.verdict((-2.0, 0.0)) == "none" and stats.verdict((-1.0, 1.0)) == "none"
    assert stats.verdict(None) == "none"


def test_reduction_is_over_per_geometry_means():
    # geometry r: ours 1, other 2 (2 scenarios); geometry e: ours 3, other 4 (4 scenarios)
    a = [1.0, 1.0, 3.0, 3.0, 3.0, 3.0]
    b = [2.0, 2.0, 4.0, 4.0, 4.0, 4.0]
    g = ["r", "r", "e", "e", "e", "e"]
    r = stats.reduction_ci(a, b, g, np.random.default_rng(0))
    assert r["value"] == pytest.approx(1 - (1 + 3) / (2 + 4))  # not 1 - 16/20 pooled
    lo, hi = r["ci"]
    assert lo <= r["value"] <= hi
    # a constant ratio in every scenario: every resample gives the same reduction
    r = stats.reduction_ci([1.0, 2.0, 3.0], [2.0, 4.0, 6.0], ["x"] * 3,
                           np.random.default_rng(0))
    assert r["value"] == pytest.approx(0.5) and r["ci"] == pytest.approx((0.5, 0.5))


def test_reduction_interval_excludes_zero_only_for_a_real_reduction():
    rng = np.random.default_rng(7)
    b = rng.lognormal(1.0, 0.3, size=300)
    g = np.repeat(["r", "e", "a"], 100)
    better = stats.reduction_ci(0.6 * b * rng.lognormal(0, 0.1, 300), b, g,
                                np.random.default_rng(0))
    assert 0.35 < better["ci"][0] < 0.4 < better["ci"][1] < 0.45
    same = stats.reduction_ci(b[rng.permutation(300)], b, g, np.random.default_rng(0))
    assert same["ci"][0] < 0 < same["ci"][1]
