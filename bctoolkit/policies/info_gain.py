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

Line 6 (``ig_depth: true``): the synthetic observation also carries the end-of-probe depth
image õ^d_i = R(x_i, a) (:func:`simulate_depth_evidence`: K renders per action, from the wrist
camera at the probe's stop, :func:`probe_end_camera`), and the weight update gains the joint
likelihood's depth term w_d L_depth(õ^d_i | x_j) (:func:`pairwise_depth_log_likelihoods`,
the K×K image comparison as array operations). One camera per action: the one at the stop
predicted for the heaviest particle x_1 (the stop heights are the contact term's evidence).
Pixels where all K images agree add a per-row constant that the weights' normalisation
removes, so they are skipped: hypotheses that render alike contribute exactly nothing.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field
from scipy.special import logsumexp

from bctoolkit.core.actions import PoseBounds
from bctoolkit.core.belief import normalise_log_weights
from bctoolkit.core.config import PluginSection, build
from bctoolkit.core.errors import ConfigError, ObservationError
from bctoolkit.core.interfaces import BatchedPairwiseLikelihood, HasJointLikelihood
from bctoolkit.core.pose import to_se3, wrap_yaw
from bctoolkit.core.registry import register
from bctoolkit.likelihoods.depth import DepthLikelihood
from bctoolkit.likelihoods.joint import JointLikelihood
from bctoolkit.policies.base import PolicyConfig, ProbePolicy, particles_of
from bctoolkit.policies.modes import mode_candidates
from bctoolkit.sim.render.base import roi_for_bounds
from bctoolkit.sim.render.profile_kernels import pairwise_score_kernel

__all__ = ["InfoGainPolicy", "information_gain", "predicted_entropies", "probe_end_camera",
           "simulate_depth_evidence", "pairwise_depth_log_likelihoods"]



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


def probe_end_camera(task, action, stop_z: float) -> np.ndarray:
    """X_WC (4, 4) of the wrist camera at a probe's stop: the tool at X_WR ∘ a with its
    origin at height ``stop_z`` [m] in W, the nominal hand-eye X_TC."""
    return to_se3(task.probe_tool_pose(action), float(stop_z)) @ task.X_TC


def simulate_depth_evidence(renderer, poses: np.ndarray, peg: np.ndarray | None) -> np.ndarray:
    """Alg. 1 line 6: õ^d_i = R(x_i, a) (K, h, w) float32 [m] (0 = no return) in the
    renderer's window (its camera set at the probe's stop), with the peg on the tool ``peg``
    (h, w) composited by a per-pixel min (None: not in view)."""
    d = np.asarray(renderer.render(poses), dtype=np.float32)
    if peg is None:
        return d
    in_front = (peg > 0) & ((d <= 0) | (peg < d))
    return np.where(in_front, peg, d).astype(np.float32)


def pairwise_depth_log_likelihoods(o_d: np.ndarray, b: float, p_out: float, c_out: float,
                                   scale: float) -> np.ndarray:
    """(K, K) [i, j] = ``scale`` · Σ_u ℓ_u(õ^d_i | x_j) (Eq. 7 with b [m], p_out, c_out) for
    the images ``o_d`` (K, ...) of the K hypotheses, over the pixels where they differ (the
    others add a per-row constant); ``scale`` = w_d / HW (``reduce: mean``) or w_d. The K²
    image comparisons run in one compiled pass (float32 pixel scores, float64 sums)."""
    K = len(o_d)
    R = np.asarray(o_d, dtype=np.float32).reshape(K, -1)
    V = R[:, np.any(R != R[:1], axis=0)]
    out = np.zeros((K, K))
    if V.shape[1] == 0:
        return out
    A, c = math.log((1.0 - p_out) / (2.0 * b)), math.log(p_out) + c_out
    pairwise_score_kernel(np.ascontiguousarray(V), np.array([A - c, -1.0 / b, c], np.float32),
                          out)
    return scale * out


@register("policy", "info_gain")
class InfoGainPolicy(ProbePolicy):
    """Alg. 1: argmax over A_dip of the one-step expected entropy reduction of the top-K belief."""

    class Config(PolicyConfig):
        kind: Literal["info_gain"] = "info_gain"
        top_k: int = Field(64, gt=0, description="K: particles kept for Alg. 1")
        likelihood: PluginSection("likelihood") = Field(
            default_factory=lambda: {"kind": "joint"},
            description="joint likelihood used when not bound to an estimator")
        ig_depth: bool = Field(
            False, description="Alg. 1 line 6: also predict each hypothesis' end-of-probe "
            "depth image and add the joint likelihood's depth term to the predicted weights "
            "(K renders per candidate; meaningful with scenario.world.depth_at_probe_end)")
        exclude_repeats: bool = Field(
            False, description="drop candidates that repeat a probe this episode already "
            "took (within repeat_radius and repeat_yaw) unless no other candidate is left")
        repeat_radius: float = Field(0.001, gt=0, description="m, probe offset (dx, dy) "
                                     "distance under which a candidate repeats a taken probe")
        repeat_yaw: float = Field(0.05, gt=0, description="rad, yaw difference under which "
                                  "a candidate repeats a taken probe")

    batched = True  # one batched pairwise call for all candidates where the likelihood offers it

    def __init__(self, cfg, task, likelihood=None):
        super().__init__(cfg, task)
        self._lik = likelihood
        self._renderer = None
        self.last_scores: np.ndarray | None = None
        self.taken: list[np.ndarray] = []  # (dx, dy, dtheta) of the probes chosen so far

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

    def _depth_likelihood(self) -> tuple[JointLikelihood, DepthLikelihood | None]:
        """The joint likelihood and its depth plugin (None: the depth term is switched off)."""
        lik = self.likelihood
        if not isinstance(lik, JointLikelihood):
            raise ConfigError(f"policy.ig_depth: needs the joint likelihood, got "
                              f"{type(lik).__name__}; set policy.ig_depth: false")
        if not (lik.cfg.use_depth and lik.cfg.w_depth > 0):
            return lik, None
        if not isinstance(lik.depth, DepthLikelihood):
            raise ConfigError("policy.ig_depth: the joint likelihood's depth plugin must be "
                              "the 'depth' likelihood; set policy.ig_depth: false")
        return lik, lik.depth

    def depth_pairwise(self, poses: np.ndarray, candidates) -> np.ndarray:
        """(|A|, K, K) the depth term of Alg. 1 lines 6-9 (zeros when the joint likelihood's
        depth term is off): per action, the K images from the camera at the stop predicted
        for the heaviest particle ``poses[0]``, compared pairwise (every pixel: the depth
        plugin's ``pixel_stride`` is not applied)."""
        lik, dl = self._depth_likelihood()
        A, K = len(candidates), len(poses)
        out = np.zeros((A, K, K))
        if dl is None:
            return out
        if self._renderer is None:  # its own camera state: the depth plugin's stays intact
            self._renderer = build("renderer", dl.cfg.renderer, self.task)
        task, intr = self.task, self.task.intrinsics
        first = lik.simulate_actions(poses[:1], list(candidates))
        z_start = task.hole_z + task.approach_height
        stop_z = np.where(first.valid, first.stop_z, z_start)
        lo, hi = poses.min(axis=0) - 1e-6, poses.max(axis=0) + 1e-6
        hull = PoseBounds(np.r_[lo[:2], -1.0], np.r_[hi[:2], 1.0])
        peg_full = dl.peg_depth(intr)
        c = dl.cfg
        scale = lik.cfg.w_depth / (intr.width * intr.height if c.reduce == "mean" else 1)
        for m, a in enumerate(candidates):
            X_WC = probe_end_camera(task, a, stop_z[m])
            roi = roi_for_bounds(task, intr, X_WC, margin_px=2, bounds=hull)
            self._renderer.set_camera(intr, X_WC, roi=roi)
            u0, v0, u1, v1 = self._renderer.roi
            peg = None if peg_full is None else peg_full[v0:v1, u0:u1]
            o_d = simulate_depth_evidence(self._renderer, poses, peg)
            out[m] = pairwise_depth_log_likelihoods(o_d, c.b, c.p_out, c.c_out, scale)
        return out

    def scores(self, belief, candidates, rng=None, batched: bool | None = None) -> np.ndarray:
        """IG(a) (|A|,) [nats] for each candidate. A non-particle belief (e.g. a UKF's
        Gaussian) is represented by K equally weighted draws (``rng``, default seed 0).
        ``batched``: see :meth:`pairwise` (the per-action path is the reference)."""
        if not candidates:
            raise ConfigError("info_gain policy: empty candidate set; see policy.candidates")
        rng = rng if rng is not None else np.random.default_rng(0)
        b = particles_of(belief, self.cfg.top_k, rng)
        D = self.depth_pairwise(b.poses, candidates) if self.cfg.ig_depth else 0.0
        return information_gain(b.log_w, self.pairwise(b.poses, candidates, batched) + D)

    def fresh(self, candidates) -> list:
        """The candidates that repeat no probe taken so far (``exclude_repeats``; all of them
        when every one repeats or the key is off)."""
        if not (self.cfg.exclude_repeats and self.taken):
            return list(candidates)
        T = np.asarray(self.taken)
        A = np.array([a.as_array() for a in candidates]).reshape(-1, 3)
        near = np.hypot(A[:, None, 0] - T[None, :, 0], A[:, None, 1] - T[None, :, 1])
        same = (near < self.cfg.repeat_radius) & (
            np.abs(wrap_yaw(A[:, None, 2] - T[None, :, 2])) < self.cfg.repeat_yaw)
        keep = [a for a, rep in zip(candidates, same.any(axis=1), strict=True) if not rep]
        return keep or list(candidates)

    def select(self, belief, candidates, rng):
        candidates = self.fresh(candidates)
        ig = self.scores(belief, candidates, rng)
        self.last_scores = ig
        a = candidates[int(np.argmax(ig))]
        self.taken.append(a.as_array())
        return a
