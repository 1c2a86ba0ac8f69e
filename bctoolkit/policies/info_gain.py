"""Myopic approximate information gain (Alg. 1) over the candidate set A_dip.

With the belief truncated to its top-K particles and renormalised (w_i, x_i), for each action a
and each particle i the observation õ_i = S(x_i, a) is simulated once, all K weights are
updated with the joint weight function (eq. 19 with the particles kept: ŵ_j ∝ w_j
L(õ_i | x_j, a)), and

    H_0 = -Σ_i w_i log w_i,   H̄(a) = Σ_i w_i H(ŵ^(i)),   IG(a) = H_0 - H̄(a),   a* = argmax IG.

The K×K matrix [i, j] = L(õ_i | x_j, a) comes from the joint likelihood's
``pairwise_log_likelihood(poses (K, 3), action) -> (K, K)`` (each (particle, action) simulated
once); where the likelihood offers ``pairwise_log_likelihoods(poses, actions) -> (|A|, K, K)``
(the ``joint`` likelihood does) all candidates come from one batched pass (one contact-model
call of |A|·K hypotheses), the same values bit for bit. The entropies are computed for all
actions at once.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field
from scipy.special import logsumexp

from bctoolkit.core.belief import normalise_log_weights
from bctoolkit.core.config import PluginSection, build
from bctoolkit.core.errors import ConfigError, ObservationError
from bctoolkit.core.interfaces import BatchedPairwiseLikelihood, HasJointLikelihood
from bctoolkit.core.registry import register
from bctoolkit.policies.base import PolicyConfig, ProbePolicy, particles_of
from bctoolkit.policies.modes import mode_candidates

__all__ = ["InfoGainPolicy", "information_gain", "predicted_entropies"]


def _entropy_rows(log_w: np.ndarray) -> np.ndarray:
    """Entropy [nats] of each row's normalised weights (rows of log-weights, -inf allowed)."""
    lz = logsumexp(log_w, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore"):
        lp = log_w - lz
    p = np.exp(lp)
    return -np.sum(p * np.where(p > 0, lp, 0.0), axis=-1)


def predicted_entropies(log_w: np.ndarray, P: np.ndarray) -> np.ndarray:
    """H(ŵ^(i)) for pairwise log-likelihoods P (..., K, K) and prior log-weights log_w (K,).

    Row i is the predicted posterior after the observation simulated from particle i. A row
    with no finite entry (õ_i impossible under every hypothesis, e.g. a failed simulation)
    carries no information: its entropy is H_0.
    """
    P = np.where(np.isnan(P), -np.inf, np.asarray(P, dtype=np.float64))
    L = log_w[None, :] + P if P.ndim == 2 else log_w[None, None, :] + P
    finite = np.any(np.isfinite(L), axis=-1)
    H0 = _entropy_rows(log_w[None, :])[0]
    L = np.where(finite[..., None], L, 0.0)
    return np.where(finite, _entropy_rows(L), H0)


def information_gain(log_w, P) -> np.ndarray:
    """IG(a) = H_0 - Σ_i w_i H(ŵ^(i)) for P (A, K, K) (or (K, K)); log_w (K,) normalised
    or not."""
    log_w = np.asarray(log_w, dtype=np.float64)
    log_w = log_w - logsumexp(log_w)  # log w_i, the entropies' prior term
    w = normalise_log_weights(log_w)
    H0 = _entropy_rows(log_w[None, :])[0]
    Hi = predicted_entropies(log_w, np.asarray(P, dtype=np.float64))
    return H0 - Hi @ w


@register("policy", "info_gain")
class InfoGainPolicy(ProbePolicy):
    """Alg. 1: argmax over A_dip of the one-step expected entropy reduction of the top-K belief."""

    class Config(PolicyConfig):
        kind: Literal["info_gain"] = "info_gain"
        top_k: int = Field(64, gt=0, description="K: particles kept for Alg. 1")
        likelihood: PluginSection("likelihood") = Field(
            default_factory=lambda: {"kind": "joint"},
            description="joint likelihood used when not bound to an estimator")

    batched = True  # one batched pairwise call for all candidates where the likelihood offers it

    def __init__(self, cfg, task, likelihood=None):
        super().__init__(cfg, task)
        self._lik = likelihood
        self.last_scores: np.ndarray | None = None

    def bind(self, estimator) -> None:
        """Use the estimator's joint likelihood (the same weight function as its updates);
        estimators without one (baselines) leave the policy's own ``likelihood``."""
        super().bind(estimator)
        if isinstance(estimator, HasJointLikelihood) and estimator.joint_likelihood is not None:
            self._lik = estimator.joint_likelihood

    @property
    def likelihood(self):
        if self._lik is None:
            self._lik = build("likelihood", self.cfg.likelihood, self.task)
        return self._lik

    def candidates(self, belief) -> list:
        """A_dip: the local grid, with ``candidates.source: modes`` preceded by the placements
        that separate the belief's yaw modes most (:func:`~bctoolkit.policies.modes.
        mode_candidates`, scored with this policy's likelihood)."""
        if self.cfg.candidates.source == "modes":
            return mode_candidates(belief, self.task, self.likelihood, self.cfg.candidates)
        return super().candidates(belief)

    def pairwise(self, poses: np.ndarray, candidates, batched: bool | None = None) -> np.ndarray:
        """(|A|, K, K) pairwise log-likelihoods of every candidate: one batched call of the
        likelihood's ``pairwise_log_likelihoods`` when it offers it (and ``batched``, default
        :attr:`batched`), else one ``pairwise_log_likelihood`` call per action."""
        lik, K, A = self.likelihood, len(poses), len(candidates)
        batched = self.batched if batched is None else batched
        if batched and isinstance(lik, BatchedPairwiseLikelihood):
            P = np.asarray(lik.pairwise_log_likelihoods(poses, list(candidates)), np.float64)
            if P.shape != (A, K, K):
                raise ObservationError(f"pairwise_log_likelihoods: expected shape ({A}, {K}, "
                                       f"{K}), got {P.shape}")
            return P
        P = np.empty((A, K, K))
        for m, a in enumerate(candidates):
            Pm = np.asarray(lik.pairwise_log_likelihood(poses, a), dtype=np.float64)
            if Pm.shape != (K, K):
                raise ObservationError(f"pairwise_log_likelihood: expected shape ({K}, {K}), "
                                       f"got {Pm.shape}")
            P[m] = Pm
        return P

    def scores(self, belief, candidates, rng=None, batched: bool | None = None) -> np.ndarray:
        """IG(a) (|A|,) [nats] for each candidate. A non-particle belief (e.g. a UKF's
        Gaussian) is represented by K equally weighted draws (``rng``, default seed 0).
        ``batched``: see :meth:`pairwise` (the per-action path is the reference)."""
        if not candidates:
            raise ConfigError("info_gain policy: empty candidate set; see policy.candidates")
        rng = rng if rng is not None else np.random.default_rng(0)
        b = particles_of(belief, self.cfg.top_k, rng)
        return information_gain(b.log_w, self.pairwise(b.poses, candidates, batched))

    def select(self, belief, candidates, rng):
        ig = self.scores(belief, candidates, rng)
        self.last_scores = ig
        return candidates[int(np.argmax(ig))]
