"""Beliefs over planar poses: a weighted particle set and a Gaussian on the manifold.

Both expose ``mean()``, ``map()``, ``sample(n, rng)`` and ``entropy()``. Weights are stored as
unnormalised log-weights ``log_w``; :func:`normalise_log_weights` is the one place that turns
them into normalised weights W (max-shifted, so shifting all log-weights changes nothing).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bctoolkit.core.errors import ObservationError
from bctoolkit.core.pose import as_poses, weighted_mean_pose, wrap_yaw

__all__ = ["ParticleBelief", "GaussianBelief", "normalise_log_weights"]


def normalise_log_weights(log_w) -> np.ndarray:
    """Normalised weights W = exp(log_w - max log_w) / Σ (N,); -inf entries get weight 0.

    If no entry is finite (all -inf) a ``FloatingPointError`` is raised: the caller must
    decide how to recover (the SMC re-explores).
    """
    log_w = np.asarray(log_w, dtype=np.float64)
    if np.any(np.isnan(log_w)):
        raise FloatingPointError("log-weights contain NaN")
    m = np.max(log_w) if log_w.size else -np.inf
    if not np.isfinite(m):
        raise FloatingPointError("all log-weights are -inf (or +inf); weights are degenerate")
    with np.errstate(over="ignore", invalid="ignore"):
        W = np.exp(log_w - m)  # max-shifted: the largest term is exp(0) = 1
    return W / W.sum()


def _per_particle(values, poses: np.ndarray, name: str) -> np.ndarray:
    """A writable float copy (N,) of ``values``, one per pose."""
    a = np.asarray(values, dtype=np.float64).reshape(-1).copy()
    if a.shape[0] != poses.shape[0]:
        raise ObservationError(
            f"ParticleBelief.{name}: expected shape ({poses.shape[0]},) to match poses, "
            f"got {a.shape}"
        )
    return a


@dataclass(frozen=True)
class ParticleBelief:
    """Weighted particle set b(x) ≈ Σ_i W_i δ(x - x_i).

    poses: (N, 3) particles (x [m], y [m], θ [rad]); log_w: (N,) unnormalised log-weights;
    log_posterior: optional (N,) unnormalised log density of each particle under the posterior
    the particles target (an SMC step's log-likelihood + log prior; NaN -> -inf). Unlike the
    weights it survives resampling, so :meth:`map` still finds the mode when all W_i are equal.
    """

    poses: np.ndarray
    log_w: np.ndarray
    log_posterior: np.ndarray | None = None
    _W: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        poses = as_poses(self.poses, "ParticleBelief.poses").copy()
        poses[:, 2] = wrap_yaw(poses[:, 2])
        log_w = _per_particle(self.log_w, poses, "log_w")
        try:
            W = normalise_log_weights(log_w)
        except FloatingPointError as e:
            raise ObservationError(f"ParticleBelief.log_w: {e}") from None
        log_post = self.log_posterior
        if log_post is not None:
            log_post = _per_particle(log_post, poses, "log_posterior")
            log_post[np.isnan(log_post)] = -np.inf
            log_post.setflags(write=False)
        for a in (poses, log_w, W):
            a.setflags(write=False)
        object.__setattr__(self, "poses", poses)
        object.__setattr__(self, "log_w", log_w)
        object.__setattr__(self, "log_posterior", log_post)
        object.__setattr__(self, "_W", W)

    @classmethod
    def uniform(cls, poses) -> ParticleBelief:
        poses = as_poses(poses)
        return cls(poses, np.zeros(len(poses)))

    def __len__(self) -> int:
        return self.poses.shape[0]

    @property
    def weights(self) -> np.ndarray:
        """Normalised weights W (N,), summing to 1."""
        return self._W

    @property
    def ess(self) -> float:
        """Effective sample size 1 / Σ W_i² (N for uniform weights, 1 for one-hot)."""
        return float(1.0 / np.sum(self._W**2))

    def mean(self) -> np.ndarray:
        """Weighted mean (3,), circular in θ."""
        return weighted_mean_pose(self.poses, self._W)

    def map(self) -> np.ndarray:
        """MAP particle (3,): the highest ``log_posterior`` when it is known and finite
        somewhere, else the highest-weight particle."""
        lp = self.log_posterior
        if lp is not None and np.any(np.isfinite(lp)):
            return self.poses[int(np.argmax(lp))].copy()
        return self.poses[int(np.argmax(self._W))].copy()

    def entropy(self) -> float:
        """Discrete entropy -Σ W log W [nats] of the weights (Alg. 1's H)."""
        W = self._W[self._W > 0]
        return float(-np.sum(W * np.log(W)))

    def top_indices(self, k: int) -> np.ndarray:
        """Indices (k,) of the k highest-weight particles, heaviest first (1 <= k <= N)."""
        k = int(min(max(k, 1), len(self)))
        return np.argsort(-self._W, kind="stable")[:k]

    def top_k(self, k: int) -> ParticleBelief:
        """The k highest-weight particles, renormalised (Alg. 1's truncation)."""
        idx = self.top_indices(k)
        lp = None if self.log_posterior is None else self.log_posterior[idx]
        return ParticleBelief(self.poses[idx], self.log_w[idx], lp)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Draw n poses (n, 3) with replacement, proportionally to the weights."""
        idx = rng.choice(len(self), size=int(n), p=self._W)
        return self.poses[idx].copy()

    def covariance(self) -> np.ndarray:
        """Weighted covariance (3, 3) with yaw residuals wrapped about the circular mean."""
        mu = self.mean()
        d = self.poses - mu
        d[:, 2] = wrap_yaw(d[:, 2])
        return (self._W[:, None] * d).T @ d

    def position_spread(self) -> float:
        """Weighted RMS distance [m] of particle positions from the weighted mean position."""
        mu = self.mean()
        d2 = np.sum((self.poses[:, :2] - mu[:2]) ** 2, axis=1)
        return float(np.sqrt(self._W @ d2))

    def yaw_spread(self, symmetry_order: int = 1) -> float:
        """Circular spread [rad] of yaw modulo a C_n symmetry: sqrt(-2 ln R̄)/n.

        With ``symmetry_order`` n, yaws are multiplied by n before taking the mean resultant
        length, so modes related by the symmetry count as one.
        """
        n = max(int(symmetry_order), 1)
        z = np.sum(self._W * np.exp(1j * n * self.poses[:, 2]))
        R = float(np.clip(np.abs(z), 1e-300, 1.0))
        return float(np.sqrt(max(-2.0 * np.log(R), 0.0)) / n)


@dataclass(frozen=True)
class GaussianBelief:
    """Gaussian on the planar pose manifold: mean (3,), covariance (3, 3) of local residuals.

    Samples are mean ⊕ ε with ε ~ N(0, cov) and the yaw wrapped.
    """

    mean_: np.ndarray
    cov: np.ndarray

    def __post_init__(self):
        mu = np.asarray(self.mean_, dtype=np.float64).reshape(-1)
        P = np.asarray(self.cov, dtype=np.float64)
        if mu.shape != (3,) or not np.all(np.isfinite(mu)):
            raise ObservationError(f"GaussianBelief.mean: expected finite shape (3,), got {mu}")
        if P.shape != (3, 3) or not np.all(np.isfinite(P)):
            raise ObservationError(
                f"GaussianBelief.cov: expected finite (3, 3), got shape {P.shape}")
        P = 0.5 * (P + P.T)
        mu = mu.copy()
        mu[2] = wrap_yaw(mu[2])
        object.__setattr__(self, "mean_", mu)
        object.__setattr__(self, "cov", P)

    def mean(self) -> np.ndarray:
        return self.mean_.copy()

    def map(self) -> np.ndarray:
        """Mode (3,): the mean, for a Gaussian (lets MAP-centred policies take either belief)."""
        return self.mean_.copy()

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        eig = np.linalg.eigvalsh(self.cov)
        P = self.cov + np.eye(3) * max(0.0, -eig.min() + 1e-18)
        s = rng.multivariate_normal(self.mean_, P, size=int(n))
        s[:, 2] = wrap_yaw(s[:, 2])
        return s

    def entropy(self) -> float:
        """Differential entropy ½ log det(2πe Σ) [nats]; -inf for a singular covariance."""
        sign, logdet = np.linalg.slogdet(2.0 * np.pi * np.e * self.cov)
        return float(0.5 * logdet) if sign > 0 else float("-inf")

    def position_spread(self) -> float:
        return float(np.sqrt(max(np.trace(self.cov[:2, :2]), 0.0)))

    def yaw_spread(self, symmetry_order: int = 1) -> float:
        return float(np.sqrt(max(self.cov[2, 2], 0.0)))
