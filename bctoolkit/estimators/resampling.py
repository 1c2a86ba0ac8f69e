"""Resampling schemes in a small decorator registry, one signature ``A = scheme(W, M, rng)``.

``W`` (N,) normalised weights, ``M`` the number of offspring, ``rng`` a
``np.random.Generator``; ``A`` (M,) int64 ancestor indices in [0, N), sorted. All schemes are
unbiased (E[#offspring of i] = M·W_i). Indices stay in range even when ``W`` sums to just
under (or over) 1: the cumulative sum is renormalised and its last entry pinned to 1.

- ``systematic`` (default): one uniform offset u ~ U[0, 1/M), points u + m/M; the offspring
  count of i is floor(M·W_i) or ceil(M·W_i).
- ``stratified``: one uniform per stratum [m/M, (m+1)/M).
- ``multinomial``: M i.i.d. draws from Categorical(W).
- ``residual``: floor(M·W_i) copies deterministically, the remaining R = M - Σ floor from
  Categorical of the residuals (multinomially).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from bctoolkit.core.errors import ConfigError, ObservationError

__all__ = ["SCHEMES", "scheme", "get_scheme", "resample", "offspring_counts"]

Scheme = Callable[[np.ndarray, int, np.random.Generator], np.ndarray]
SCHEMES: dict[str, Scheme] = {}


def scheme(name: str):
    """Decorator registering a resampling scheme ``fn(W, M, rng) -> A`` under ``name``."""

    def deco(fn: Scheme) -> Scheme:
        if name in SCHEMES and SCHEMES[name] is not fn:
            raise ConfigError(f"resampling scheme {name!r} is already registered")
        SCHEMES[name] = fn
        return fn

    return deco


def get_scheme(name: str) -> Scheme:
    if name not in SCHEMES:
        raise ConfigError(
            f"resampling: unknown scheme {name!r}; valid schemes: {', '.join(sorted(SCHEMES))}"
        )
    return SCHEMES[name]


def _check(W, M) -> tuple[np.ndarray, int]:
    W = np.asarray(W, dtype=np.float64).reshape(-1)
    if W.size == 0 or not np.all(np.isfinite(W)) or np.any(W < 0) or W.sum() <= 0:
        raise ObservationError(
            "resampling W: expected finite non-negative weights with a positive sum "
            f"(got size {W.size}, sum {W.sum() if W.size else 0.0})"
        )
    M = int(M)
    if M < 1:
        raise ObservationError(f"resampling M: expected a positive number of offspring, got {M}")
    return W, M


def _cdf(W: np.ndarray) -> np.ndarray:
    c = np.cumsum(W)
    c /= c[-1]
    c[-1] = 1.0  # pin: points u < 1 always land at an index < N
    return c


def _search(cdf: np.ndarray, u: np.ndarray) -> np.ndarray:
    # first index with cdf > u (zero-weight particles never selected)
    A = np.searchsorted(cdf, u, side="right")
    return np.minimum(A, cdf.size - 1).astype(np.int64)


@scheme("systematic")
def systematic(W, M, rng: np.random.Generator) -> np.ndarray:
    W, M = _check(W, M)
    u = (rng.uniform() + np.arange(M)) / M
    return _search(_cdf(W), u)


@scheme("stratified")
def stratified(W, M, rng: np.random.Generator) -> np.ndarray:
    W, M = _check(W, M)
    u = (rng.uniform(size=M) + np.arange(M)) / M
    return _search(_cdf(W), u)


@scheme("multinomial")
def multinomial(W, M, rng: np.random.Generator) -> np.ndarray:
    W, M = _check(W, M)
    u = np.sort(rng.uniform(size=M))
    return _search(_cdf(W), u)


@scheme("residual")
def residual(W, M, rng: np.random.Generator) -> np.ndarray:
    W, M = _check(W, M)
    W = W / W.sum()
    n_det = np.floor(M * W).astype(np.int64)
    A_det = np.repeat(np.arange(W.size, dtype=np.int64), n_det)
    R = M - int(n_det.sum())
    if R == 0:
        return A_det
    res = M * W - n_det
    A_res = multinomial(res, R, rng) if res.sum() > 0 else rng.integers(0, W.size, size=R)
    return np.sort(np.concatenate([A_det, A_res]))


def resample(name: str, W, M: int, rng: np.random.Generator) -> np.ndarray:
    """Ancestor indices (M,) by the named scheme."""
    return get_scheme(name)(W, M, rng)


def offspring_counts(A: np.ndarray, N: int) -> np.ndarray:
    """Number of offspring (N,) of each particle for ancestor indices A."""
    return np.bincount(np.asarray(A, dtype=np.int64), minlength=int(N))
