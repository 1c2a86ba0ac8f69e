"""Statistics of a sweep report: intervals, paired tests and proportions (scipy.stats).

- :func:`mean_ci`: the mean of a sample and its bootstrap interval (BCa);
- :func:`median`: the sample median;
- :func:`paired_difference`: mean of paired differences ``a - b``, its bootstrap interval and
  the Wilcoxon signed-rank p-value;
- :func:`verdict`: "a better" / "b better" / "no significant difference" from a paired
  interval of an error difference (lower is better);
- :func:`wilson_interval`: the Wilson score interval of a proportion ``k / n``;
- :func:`reduction_ci`: the relative reduction ``1 - mean_g(a) / mean_g(b)`` over geometries
  (per-geometry means, then their mean) and its paired bootstrap interval;
- :func:`curve_ci`: per column of (episodes × steps) curves, the mean over episodes and its
  percentile bootstrap interval (episodes resampled whole), for the figures' bands;
- :func:`stat_rng`: the generator of one statistic, seeded by the report seed and its label.

Every bootstrap takes an explicit ``np.random.Generator``: the same data and seed give the
same interval.
"""

from __future__ import annotations

import warnings
import zlib

import numpy as np
from scipy import stats

__all__ = ["CONFIDENCE", "N_RESAMPLES", "stat_rng", "mean_ci", "median", "paired_difference",
           "verdict", "wilson_interval", "reduction_ci", "curve_ci"]

CONFIDENCE = 0.95
N_RESAMPLES = 9999


def stat_rng(seed: int, *labels) -> np.random.Generator:
    """The generator of the statistic named by ``labels`` (e.g. method, geometry, column),
    from the report's ``seed``: independent of the order statistics are computed in."""
    tag = zlib.crc32("\x1f".join(map(str, labels)).encode())
    return np.random.default_rng([int(seed), tag])


def _finite(x) -> np.ndarray:
    a = np.asarray([v for v in x if v is not None], dtype=np.float64).reshape(-1)
    return a[np.isfinite(a)]


def _bootstrap(data: tuple, statistic, rng, confidence, n_resamples, paired=False):
    """(low, high) of ``scipy.stats.bootstrap`` (BCa; the percentile interval where BCa is
    undefined, e.g. a resampled statistic that is almost constant)."""
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # DegenerateDataWarning: the fallback handles it
            res = stats.bootstrap(data, statistic, n_resamples=n_resamples,
                                  confidence_level=confidence, method=method, paired=paired,
                                  batch=1000, vectorized=True, rng=rng)
        lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if np.isfinite(lo) and np.isfinite(hi):
            return lo, hi
    return None


def mean_ci(x, rng: np.random.Generator, confidence: float = CONFIDENCE,
            n_resamples: int = N_RESAMPLES) -> dict:
    """``{"mean", "ci": (low, high) | None, "n"}`` of the finite values of ``x``; the interval
    is None for fewer than 2 values, ``(v, v)`` for a constant sample."""
    a = _finite(x)
    if a.size == 0:
        return {"mean": None, "ci": None, "n": 0}
    mu = float(a.mean())
    if a.size < 2:
        return {"mean": mu, "ci": None, "n": 1}
    if np.ptp(a) == 0:
        return {"mean": mu, "ci": (mu, mu), "n": int(a.size)}
    ci = _bootstrap((a,), lambda s, axis=-1: np.mean(s, axis=axis), rng, confidence,
                    n_resamples)
    return {"mean": mu, "ci": ci, "n": int(a.size)}


def median(x) -> float | None:
    """The median of the finite values of ``x``; None if there are none."""
    a = _finite(x)
    return float(np.median(a)) if a.size else None


def _wilcoxon_p(d: np.ndarray) -> float | None:
    """Two-sided Wilcoxon signed-rank p-value of differences ``d``; 1 if all are zero."""
    if d.size == 0:
        return None
    if not np.any(d != 0):
        return 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # small samples: scipy notes the exact/normal choice
        p = float(stats.wilcoxon(d, zero_method="wilcox", alternative="two-sided").pvalue)
    return p if np.isfinite(p) else None


def paired_difference(a, b, rng: np.random.Generator, confidence: float = CONFIDENCE,
                      n_resamples: int = N_RESAMPLES) -> dict:
    """Paired differences ``d = a - b`` (same scenarios, same order; a pair with a missing or
    non-finite value is dropped): ``{"mean", "median", "ci", "p", "n"}`` with the bootstrap
    interval of the mean difference and the Wilcoxon signed-rank p-value."""
    a = np.asarray([np.nan if v is None else v for v in a], dtype=np.float64)
    b = np.asarray([np.nan if v is None else v for v in b], dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"paired samples differ in length: {a.size} vs {b.size}")
    d = (a - b)[np.isfinite(a) & np.isfinite(b)]
    out = mean_ci(d, rng, confidence, n_resamples)
    out.update(median=median(d), p=_wilcoxon_p(d))
    return out


def verdict(ci) -> str:
    """For an interval of ``error(a) - error(b)``: ``"a"`` (a significantly lower: the interval
    lies below zero), ``"b"`` (above zero) or ``"none"`` (it contains zero, or is unknown)."""
    if ci is None:
        return "none"
    lo, hi = ci
    if hi < 0:
        return "a"
    if lo > 0:
        return "b"
    return "none"


def wilson_interval(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float] | None:
    """Wilson score interval of the proportion ``k / n`` (None for ``n = 0``)."""
    if n <= 0:
        return None
    ci = stats.binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence,
                                                        method="wilson")
    return float(ci.low), float(ci.high)


def _reduction_stat(group: np.ndarray, n_groups: int):
    """The statistic ``1 - mean_g(mean a_g) / mean_g(mean b_g)`` over the groups present in a
    (resampled) sample, vectorized over leading axes."""

    def stat(a, b, g, axis=-1):
        ma, mb, present = [], [], []
        for k in range(n_groups):
            m = g == k
            n = m.sum(axis=axis)
            with np.errstate(invalid="ignore", divide="ignore"):
                ma.append((a * m).sum(axis=axis) / n)
                mb.append((b * m).sum(axis=axis) / n)
            present.append(n > 0)
        ma, mb, present = np.stack(ma), np.stack(mb), np.stack(present)
        na = np.where(present, ma, 0.0).sum(axis=0)
        nb = np.where(present, mb, 0.0).sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            return 1.0 - na / nb

    return stat


def reduction_ci(a, b, group, rng: np.random.Generator, confidence: float = CONFIDENCE,
                 n_resamples: int = N_RESAMPLES) -> dict:
    """Relative reduction of errors ``a`` over paired errors ``b`` (one pair per scenario;
    ``group``: each scenario's geometry label): ``{"value", "ci", "n"}`` with ``value = 1 -
    mean_g(mean a_g) / mean_g(mean b_g)`` and the bootstrap interval over scenarios (paired,
    the per-geometry means recomputed in each resample)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    labels = list(dict.fromkeys(group))
    g = np.asarray([labels.index(x) for x in group], dtype=np.int64)
    ok = np.isfinite(a) & np.isfinite(b)
    a, b, g = a[ok], b[ok], g[ok]
    if a.size == 0:
        return {"value": None, "ci": None, "n": 0}
    stat = _reduction_stat(g, len(labels))
    value = float(stat(a, b, g))
    if not np.isfinite(value):
        return {"value": None, "ci": None, "n": int(a.size)}
    if a.size < 2:
        return {"value": value, "ci": None, "n": int(a.size)}
    if np.ptp(a) == 0 and np.ptp(b) == 0:
        return {"value": value, "ci": (value, value), "n": int(a.size)}
    ci = _bootstrap((a, b, g), stat, rng, confidence, n_resamples, paired=True)
    return {"value": value, "ci": ci, "n": int(a.size)}


def curve_ci(curves, rng: np.random.Generator, confidence: float = CONFIDENCE,
             n_resamples: int = 1000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mean, low, high) per column of ``curves`` (episodes × steps, NaN where an episode has
    no such step): the mean over the episodes that have the step and its percentile bootstrap
    interval, episodes resampled whole (``scipy.stats.bootstrap``, ``axis=0``); low = high =
    mean where fewer than 2 episodes, or all equal, have the step."""
    c = np.asarray(curves, dtype=np.float64)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # columns a resample leaves empty: NaN, handled below
        mu = np.nanmean(c, axis=0)
        if c.shape[0] < 2:
            return mu, mu.copy(), mu.copy()
        res = stats.bootstrap((c,), lambda x, axis: np.nanmean(x, axis=axis), axis=0,
                              n_resamples=n_resamples, confidence_level=confidence,
                              method="percentile", vectorized=True, rng=rng)
    lo = np.asarray(res.confidence_interval.low, dtype=np.float64)
    hi = np.asarray(res.confidence_interval.high, dtype=np.float64)
    flat = (np.sum(np.isfinite(c), axis=0) < 2) | ~np.isfinite(lo) | ~np.isfinite(hi)
    return mu, np.where(flat, mu, lo), np.where(flat, mu, hi)
