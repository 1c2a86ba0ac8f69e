"""Explore–exploit proposal of eq. 15 with its exact log-density.

    π_k(x) = α U(X) + (1 - α) Σ_j w_{k-1}^(j) K(x | x_{k-1}^(j))

U(X) is the uniform density 1/vol over the bounds (Lebesgue measure on (x [m], y [m],
θ [rad])); K is a Gaussian kernel with standard deviations σ = (σ_x, σ_y, σ_θ), the yaw part a
*wrapped* normal on the circle, so its density integrates to 1 over θ ∈ (-π, π]. The kernel is
not truncated to the bounds: draws that leave the bounds keep their exact mixture density and
get prior 0 (weight 0) in the estimator.

``kernel_mixture_log_density`` is also the smoothed previous belief b̂_{k-1} the estimator
uses as the step's prior (see ``bctoolkit.estimators.smc``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import logsumexp

from bctoolkit.core.actions import PoseBounds
from bctoolkit.core.errors import ConfigError
from bctoolkit.core.pose import wrap_yaw

__all__ = ["ExploreExploitProposal", "ProposalDraw", "wrapped_normal_log_density",
           "kernel_log_density", "kernel_mixture_log_density", "compress_particles"]

_LOG_2PI = float(np.log(2.0 * np.pi))
_CHUNK = 1 << 16  # entries of one (n_x, n_centres) block (cache-sized)


def _sigma(sigma) -> np.ndarray:
    s = np.asarray(sigma, dtype=np.float64).reshape(-1)
    if s.shape != (3,) or not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise ConfigError("kernel sigma: expected 3 positive numbers "
                          f"(σ_x [m], σ_y [m], σ_θ [rad]), got {sigma}")
    return s


def wrapped_normal_log_density(d_theta, sigma_theta: float) -> np.ndarray:
    """log of the wrapped normal WN(d; 0, σ²) = Σ_n N(d + 2πn; 0, σ²) on (-π, π] [1/rad]."""
    d = np.asarray(wrap_yaw(np.asarray(d_theta, dtype=np.float64)))
    norm = -0.5 * _LOG_2PI - np.log(sigma_theta)
    if sigma_theta <= 0.7:
        # |d| <= π: the two nearest images are d and d - 2π sign(d); their log-ratio is
        # -2π(π - |d|)/σ². The next image, d + 2π sign(d), is smaller by at least
        # exp(-2π²/σ²) < 4e-18.
        z = d / sigma_theta
        second_image = np.exp(-2.0 * np.pi * (np.pi - np.abs(d)) / sigma_theta**2)
        return -0.5 * z * z + np.log1p(second_image) + norm
    n_w = int(np.ceil(4.0 * sigma_theta / np.pi)) + 1
    n = np.arange(-n_w, n_w + 1, dtype=np.float64)
    z = (d[..., None] + 2.0 * np.pi * n) / sigma_theta
    return logsumexp(-0.5 * z * z, axis=-1) + norm


def kernel_log_density(x, c, sigma) -> np.ndarray:
    """log K(x | c) for broadcastable pose arrays x, c (..., 3) [1/(m² rad)]."""
    s = _sigma(sigma)
    x = np.asarray(x, dtype=np.float64)
    c = np.asarray(c, dtype=np.float64)
    zx = (x[..., 0] - c[..., 0]) / s[0]
    zy = (x[..., 1] - c[..., 1]) / s[1]
    lp = -0.5 * (zx * zx + zy * zy) - _LOG_2PI - np.log(s[0] * s[1])
    return lp + wrapped_normal_log_density(x[..., 2] - c[..., 2], s[2])


def compress_particles(centres, W) -> tuple[np.ndarray, np.ndarray]:
    """Merge duplicate particles (after resampling) and drop zero weights: (C, 3), (C,)."""
    centres = np.asarray(centres, dtype=np.float64)
    W = np.asarray(W, dtype=np.float64)
    keep = W > 0
    centres, W = centres[keep], W[keep]
    u, inv = np.unique(centres, axis=0, return_inverse=True)
    return u, np.bincount(inv.reshape(-1), weights=W, minlength=len(u))


def kernel_mixture_log_density(x, centres, W, sigma) -> np.ndarray:
    """log Σ_j W_j K(x | c_j) for x (n, 3), centres (C, 3), W (C,) (normalised here).

    Dense over (n, C) blocks, shifted by each row's nearest centre so no row underflows; the
    second yaw image of the wrapped kernel is added only where it exceeds 1e-16 relative.
    Accuracy: ~1e-6 relative in the density (float32 blocks).
    """
    x = np.atleast_2d(np.asarray(x, dtype=np.float64))
    s = _sigma(sigma)
    c, w = compress_particles(centres, W)
    w = w / w.sum()
    if s[2] > 0.7:  # wide yaw kernel: the generic many-image sum
        out = np.empty(len(x))
        step = max(1, _CHUNK // max(len(c), 1))
        for a in range(0, len(x), step):
            lk = kernel_log_density(x[a:a + step, None, :], c[None, :, :], s)
            out[a:a + step] = logsumexp(lk + np.log(w)[None, :], axis=1)
        return out
    norm = -1.5 * _LOG_2PI - np.log(s[0] * s[1] * s[2])
    band = np.pi - 37.0 * s[2] ** 2 / (2.0 * np.pi)  # |dθ| beyond this: add the image term
    # float32 blocks (relative error ~1e-6 in the density) on coordinates centred on the
    # first centre and scaled by σ, so the float32 differences keep their precision
    f = np.float32
    o = c[0]
    cs = ((c - o) / s).astype(f)
    xs = ((x - o) / s).astype(f)
    cth, xth = c[:, 2].astype(f), x[:, 2].astype(f)
    w32 = w.astype(f)
    two_pi, inv_s2 = f(2.0 * np.pi), f(1.0 / s[2])
    out = np.empty(len(x))
    step = max(1, _CHUNK // max(len(c), 1))
    for a in range(0, len(x), step):
        b = slice(a, a + step)
        dth = xth[b, None] - cth[None, :]
        dth -= two_pi * np.round(dth / two_pi)
        D = xs[b, None, 0] - cs[None, :, 0]
        D *= D
        zy = xs[b, None, 1] - cs[None, :, 1]
        zy *= zy
        D += zy
        zy = dth * inv_s2
        zy *= zy
        D += zy
        m = D.min(axis=1)
        D -= m[:, None]
        D *= f(-0.5)
        E = np.exp(D, out=D)
        far = np.abs(dth) > band
        if np.any(far):
            d_far = np.abs(dth[far].astype(np.float64))
            E[far] *= 1.0 + np.exp(-2.0 * np.pi * (np.pi - d_far) / s[2] ** 2)
        out[b] = -0.5 * m.astype(np.float64) + np.log((E @ w32).astype(np.float64)) + norm
    return out


@dataclass(frozen=True)
class ProposalDraw:
    """Draws from π_k: poses (n, 3), log π_k (n,), log Σ_j W_j K (n,) (b̂_{k-1}, -inf when
    there is no previous belief), explored (n,) bool (drawn from U)."""

    poses: np.ndarray
    log_pi: np.ndarray
    log_mix: np.ndarray
    explored: np.ndarray


class ExploreExploitProposal:
    """π_k of eq. 15 over ``bounds`` with kernel std ``sigma`` (σ_x, σ_y, σ_θ) and exploration
    probability ``alpha`` ∈ [0, 1]."""

    def __init__(self, bounds: PoseBounds, sigma, alpha: float):
        if not (0.0 <= float(alpha) <= 1.0):
            raise ConfigError(f"proposal alpha: expected a probability in [0, 1], got {alpha}")
        self.bounds = bounds
        self.sigma = _sigma(sigma)
        self.alpha = float(alpha)

    def log_uniform(self, x) -> np.ndarray:
        return self.bounds.log_density(x)

    def log_density(self, x, centres=None, W=None) -> tuple[np.ndarray, np.ndarray]:
        """(log π_k(x), log Σ_j W_j K(x | c_j)) for x (n, 3). With no previous belief
        (``centres`` None) π_k is the uniform U whatever α is, as in :meth:`sample`."""
        x = np.atleast_2d(np.asarray(x, dtype=np.float64))
        log_u = self.log_uniform(x)
        if centres is None:
            return log_u, np.full(len(x), -np.inf)
        if self.alpha >= 1.0:
            return log_u, kernel_mixture_log_density(x, centres, W, self.sigma)
        log_mix = kernel_mixture_log_density(x, centres, W, self.sigma)
        with np.errstate(divide="ignore"):
            la, lb = np.log(self.alpha), np.log1p(-self.alpha)
        return np.logaddexp(la + log_u, lb + log_mix), log_mix

    def sample(self, n: int, rng: np.random.Generator, centres=None, W=None) -> ProposalDraw:
        """n i.i.d. draws from π_k and their exact log-density. With no previous belief
        (``centres`` None, the b_0 case) π_k is the uniform U whatever α is."""
        n = int(n)
        alpha = 1.0 if centres is None else self.alpha
        explored = rng.uniform(size=n) < alpha
        x = np.empty((n, 3))
        n_u = int(explored.sum())
        if n_u:
            x[explored] = self.bounds.sample(n_u, rng)
        if n_u < n:
            c = np.asarray(centres, dtype=np.float64)
            w = np.asarray(W, dtype=np.float64)
            A = rng.choice(len(c), size=n - n_u, p=w / w.sum())
            xk = c[A] + rng.standard_normal((n - n_u, 3)) * self.sigma
            xk[:, 2] = wrap_yaw(xk[:, 2])
            x[~explored] = xk
        if centres is None:
            log_pi, log_mix = self.log_uniform(x), np.full(n, -np.inf)
        else:
            log_pi, log_mix = self.log_density(x, centres, W)
        return ProposalDraw(x, log_pi, log_mix, explored)
