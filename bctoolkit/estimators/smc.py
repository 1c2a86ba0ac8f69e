"""BayesContact SMC (``smc``, the paper's BC / BCv-SMC) and its particle-filter variant
(``pf``, BCv-PF: the same without MH moves).

One update k, for a depth image (vision phase, k ≤ γ) or a probe (contact phase, k > γ):

1. Propose N particles from the explore–exploit mixture π_k (Eq. 12,
   :mod:`bctoolkit.estimators.proposal`): α U(X) + (1-α) Σ_j w_{k-1}^(j) K(x | x_{k-1}^(j));
   for b_0 the uniform U (α = 1).
2. Weight (Eq. 13 / 16): log w = L(o_k | x, a_k) + log p_{k-1}(x) - log π_k(x). The step's
   prior p_{k-1} is p_0 for the first update and afterwards the kernel-smoothed previous belief
   b̂_{k-1}(x) = Σ_j w_{k-1}^(j) K(x | x_{k-1}^(j)) restricted to the support X (the paper writes
   log p_0, which is the first step's prior; with b̂_{k-1} the recursion is Eq. 2 and α = 0
   makes the correction vanish; the smoothing adds the kernel variance once per step, see
   tests/test_smc.py::test_gaussian_recursion_known_variance). ``weight_correction = False`` is the paper's uncorrected
   variant: log w = L (still 0 outside the support).
3. Resample (``systematic`` by default) every step or when ESS/N < ``ess_threshold``.
4. Vision phase: random-walk MH rejuvenation (Eq. 14-15), ``mh_sweeps`` sweeps with Gaussian
   steps ``mh_step`` (delayed acceptance: the prior ratio is tested before the likelihood is
   evaluated, which is exact and saves renders), targeting the step's posterior
   L + log p_{k-1} (``mh_target = "posterior"``) or Eq. 15 literally, L + log p_0 (``"likelihood"``). MH never changes the
   weights. Contact phase: no MH by default (``mh_sweeps_contact``).

Defaults that differ from the paper as written (set ``beta_depth: 1, mh_jump_prob: 0`` for
the literal algorithm):

- ``beta_depth = 32``: the depth score of Eq. 3 is a per-pixel *mean*; on the default 64×64
  camera a 1 mm shift costs only ~0.12 nats, so with β = 1 the vision posterior stays nearly
  the prior (ESS ≈ 0.9 N after a frame; estimates 3-4 mm off, yaw arbitrary). β = 32 makes 1 mm
  ≈ 4.8 nats. Chosen from a sweep over β ∈ {1, 8, 32, 128} (N = 1000, 3 frames, rendered at
  three bench poses, not the experiment scenarios): β = 128 collapsed onto a wrong yaw mode at
  one of them, β = 8 kept 0.07-0.28 of the mass at the true mode, β = 32 kept 0.17-0.79.
- ``mh_jump_prob = 0.2``: besides the random walk of Eq. 14, an MH proposal adds a yaw jump
  of ±π/2 or π (a symmetric move, still exact MH) with this probability, so the vision
  posterior keeps the near-symmetric yaw modes that contact probing then separates (Fig. 5's
  0°/90°/180° clusters); with random-walk moves only, the first SIR step from the uniform
  (ESS ≈ 1) commits to one mode.

- ``point_estimate = "mode_mean"`` (``mean`` is the paper's weighted mean): the vision
  posterior often keeps a second yaw mode (near-symmetric pockets), and the weighted mean is
  dragged between the modes. Measured on the tuning sweep (16 paired BC-IG episodes, same
  beliefs, contact_target full): mean ADD-S after vision 2.51 -> 2.03 mm, after probing
  0.76 -> 0.67 mm; with the recursive contact phase (19 paired) after vision 2.55 -> 2.12 mm.
- ``contact_target = "full"`` (an option; the default is the paper's recursion): the pose is static, so the contact-phase posterior after probe
  k is b̂_γ(x) Π_{i≤k} L(o_i | x, a_i), with b̂_γ the vision posterior smoothed by the contact
  kernel *once*. The recursion of Eq. 16 instead uses the kernel-smoothed previous belief as the
  prior at every probe, which inflates the belief by the kernel covariance per probe (σ = 0.5 mm
  per axis: +0.7 mm RMS position in quadrature per probe) so that a probe that only constrains
  one direction loses what the vision phase knew about the others. Measured on the tuning set
  (configs/tuning_contact.yaml, pose seed 7, seed 100, N = 1000, 6 probes): the position spread
  stayed at 1.0-1.3 mm through the probes with ``recursive``. But the ADD-S effect measured
  neutral on the tuning sweep (poses 0-4, seeds 100-101, BC-IG): mean final ADD-S over the
  geometries 1.53 (recursive) vs 1.52 mm (full), insertions 39 vs 33 of 50, with the rigid
  contact model; with the slip-in alternative and mode_mean (19 paired episodes) 0.80 vs
  0.81 mm, 16 vs 17 of 19; "full" costs ~12% more wall time. So ``recursive`` stays the
  default. ``full`` still proposes from π_k (Eq. 12) around the previous particles; the
  weights are target / π_k, so every earlier probe's likelihood is re-evaluated on the new draws
  (k contact-model batches at probe k). ``contact_target: recursive`` gives Eq. 16 literally.

Degenerate weights (every log w is -inf or NaN) never crash: the update re-explores from π
with α = 1 (the uniform over X, prior p_0), warns and records ``degenerate`` in the
diagnostics; if that is degenerate too the belief becomes the uniform draws with equal weights.
"""

from __future__ import annotations

import logging
import time
import warnings
from typing import Any, Literal

import numpy as np
from pydantic import Field, field_validator
from scipy.special import logsumexp

from bctoolkit.core.actions import PoseBounds, ProbeAction
from bctoolkit.core.belief import ParticleBelief
from bctoolkit.core.config import PluginConfig, build
from bctoolkit.core.errors import BctoolkitError, ConfigError, ObservationError
from bctoolkit.core.interfaces import Estimator
from bctoolkit.core.observations import ContactObservation, DepthObservation
from bctoolkit.core.pose import wrap_yaw
from bctoolkit.core.registry import register
from bctoolkit.estimators import resampling
from bctoolkit.estimators.proposal import (
    ExploreExploitProposal,
    compress_particles,
    kernel_mixture_log_density,
)

__all__ = ["SMCEstimator", "PFEstimator", "mh_rejuvenate", "mh_rejuvenate_delayed", "mode_mean_pose",
           "DegenerateWeightsWarning"]

log = logging.getLogger(__name__)


class DegenerateWeightsWarning(RuntimeWarning):
    """All importance weights were zero or NaN; the SMC re-explored from the uniform."""


def _sigma3(v, name):
    a = [float(x) for x in v]
    if len(a) != 3 or not all(np.isfinite(x) and x > 0 for x in a):
        raise ValueError(f"{name}: expected 3 positive numbers [σ_x (m), σ_y (m), σ_θ (rad)]")
    return a


def _plugin_dict(v):
    if isinstance(v, str):
        v = {"kind": v}
    if not isinstance(v, dict) or "kind" not in v:
        raise ValueError("expected a likelihood plugin section with a 'kind' key, e.g. {kind: depth}")
    return v


class _BaseConfig(PluginConfig):
    num_particles: int = Field(2000, gt=0, description="N in the vision phase")
    num_particles_contact: int | None = Field(None, gt=0, description="N in the contact phase; null: num_particles")
    alpha: float = Field(0.2, ge=0, le=1, description="exploration probability α of Eq. 12, vision phase (b_0 uses 1)")
    alpha_contact: float = Field(0.02, ge=0, le=1, description="α in the contact phase (near 0)")
    kernel_sigma: list[float] = Field(default_factory=lambda: [1e-3, 1e-3, 0.03],
                                      description="σ of K (m, m, rad), vision phase")
    kernel_sigma_contact: list[float] = Field(default_factory=lambda: [5e-4, 5e-4, 0.01],
                                              description="σ of K (m, m, rad), contact phase")
    resampling: str = Field("systematic", description="systematic | multinomial | stratified | residual")
    resample_when: Literal["always", "ess"] = "always"
    ess_threshold: float = Field(0.5, ge=0, le=1, description="resample when ESS/N < this (resample_when=ess)")
    weight_correction: bool = Field(True, description="log p - log π correction of Eq. 13/16; False: the paper's uncorrected variant")
    point_estimate: Literal["mean", "map", "mode_mean"] = Field(
        "mode_mean", description="mean: weighted mean (circular in θ); map: highest-weight particle; "
        "mode_mean: weighted mean of the particles within mode_radius of the particle of highest "
        "kernel density (mode_bandwidth), see mode_mean_pose")
    mode_bandwidth: list[float] = Field(default_factory=lambda: [1e-3, 1e-3, 0.05],
                                        description="mode_mean: σ of the density kernel (m, m, rad)")
    mode_radius: list[float] = Field(default_factory=lambda: [2e-3, 2e-3, 0.2],
                                     description="mode_mean: |Δx|, |Δy|, |Δθ| of the particles averaged (m, m, rad)")
    beta_depth: float = Field(32.0, gt=0, description="likelihood scale β: the vision phase weights by β·L_depth (1: Eq. 13 as written; see the module docstring)")
    beta_contact: float = Field(1.0, gt=0, description="β of the contact phase: weights by β·L_joint (1: Eq. 16)")
    # recursive (the paper's Eq. 16) stays the default: on the tuning sweep "full" measured
    # neutral (module docstring: 50 paired episodes 1.53 vs 1.52 mm, 19 with slip-in 0.80 vs 0.81 mm).
    contact_target: Literal["recursive", "full"] = Field(
        "recursive", description="contact-phase target: 'recursive' (Eq. 16 as written: prior = the kernel-"
        "smoothed previous belief, which adds the kernel variance once per probe) or 'full' (prior = "
        "the vision posterior b̂_γ smoothed once, times every probe's likelihood so far; see the module docstring)")
    depth_likelihood: dict[str, Any] = Field(default_factory=lambda: {"kind": "depth"})
    joint_likelihood: dict[str, Any] = Field(default_factory=lambda: {"kind": "joint"})

    _s = field_validator("kernel_sigma", "kernel_sigma_contact", "mode_bandwidth", "mode_radius")(
        classmethod(lambda cls, v, info: _sigma3(v, info.field_name)))
    _p = field_validator("depth_likelihood", "joint_likelihood", mode="before")(
        classmethod(lambda cls, v: _plugin_dict(v)))

    @field_validator("resampling")
    @classmethod
    def _scheme(cls, v):
        if v not in resampling.SCHEMES:
            raise ValueError(f"unknown resampling scheme {v!r}; valid: {', '.join(sorted(resampling.SCHEMES))}")
        return v


class SMCConfig(_BaseConfig):
    """BayesContact SMC: SIR + MH rejuvenation in the vision phase, SIR in the contact phase."""

    kind: Literal["smc"] = "smc"
    mh_sweeps: int = Field(10, ge=0, description="MH sweeps after each vision update")
    mh_sweeps_contact: int = Field(0, ge=0, description="MH sweeps after each contact update (0: paper)")
    mh_step: list[float] = Field(default_factory=lambda: [5e-4, 5e-4, 0.01],
                                 description="std of the MH random walk (m, m, rad)")
    mh_target: Literal["posterior", "likelihood"] = "posterior"
    mh_jump_prob: float = Field(0.2, ge=0, le=1, description="probability of a yaw mode jump per MH proposal (0: Eq. 14 only)")
    mh_yaw_jumps: list[float] = Field(default_factory=lambda: [np.pi / 2, np.pi, -np.pi / 2],
                                      description="yaw jumps [rad], closed under negation")

    _m = field_validator("mh_step")(classmethod(lambda cls, v, info: _sigma3(v, info.field_name)))
    _j = field_validator("mh_yaw_jumps")(classmethod(lambda cls, v: _check_jumps(v)))


class PFConfig(_BaseConfig):
    """Particle filter: the SMC without MH moves."""

    kind: Literal["pf"] = "pf"


# ----------------------------------------------------------------------------- MH kernel
def mh_rejuvenate(poses, log_target, step, sweeps: int, rng: np.random.Generator,
                  log_t=None):
    """Random-walk Metropolis–Hastings on each particle independently (Eq. 14-15).

    poses (N, 3); ``log_target(x (N, 3)) -> (N,)`` unnormalised log target (finite or -inf);
    step (3,) std of the Gaussian perturbation (ε_x, ε_y, ε_θ), yaw wrapped (a symmetric
    proposal on R² × S¹, so A = min(1, exp(Δ log target))). Returns (poses, log_t,
    acceptance rate per sweep).
    """
    x = np.array(poses, dtype=np.float64, copy=True)
    step = np.asarray(step, dtype=np.float64)
    lt = np.asarray(log_target(x) if log_t is None else log_t, dtype=np.float64).copy()
    rates = []
    for _ in range(int(sweeps)):
        xp = x + rng.standard_normal(x.shape) * step
        xp[:, 2] = wrap_yaw(xp[:, 2])
        ltp = np.asarray(log_target(xp), dtype=np.float64)
        ltp = np.where(np.isnan(ltp), -np.inf, ltp)
        with np.errstate(invalid="ignore"):
            d = ltp - lt  # -inf - -inf = nan -> rejected
        accept = np.log(rng.uniform(size=len(x))) < np.where(np.isnan(d), -np.inf, d)
        x[accept] = xp[accept]
        lt[accept] = ltp[accept]
        rates.append(float(np.mean(accept)))
    return x, lt, rates


def _jump_proposal(x, step, rng, yaw_jumps, jump_prob):
    """x + ε, and with probability ``jump_prob`` also θ + J, J uniform over ``yaw_jumps`` (a set
    closed under negation mod 2π, so the proposal stays symmetric)."""
    xp = x + rng.standard_normal(x.shape) * step
    if jump_prob > 0 and len(yaw_jumps):
        J = np.asarray(yaw_jumps, dtype=np.float64)
        jump = rng.uniform(size=len(x)) < jump_prob
        xp[jump, 2] += J[rng.integers(len(J), size=int(jump.sum()))]
    xp[:, 2] = wrap_yaw(xp[:, 2])
    return xp


def _check_jumps(jumps):
    J = np.mod(np.asarray(jumps, dtype=np.float64), 2 * np.pi)
    for j in J:
        if not np.any(np.abs(wrap_yaw(J + j)) < 1e-9):
            raise ValueError(f"mh_yaw_jumps: {jumps} is not closed under negation (mod 2π); "
                             "the MH proposal must be symmetric, e.g. [1.5708, 3.1416, -1.5708]")
    return [float(x) for x in jumps]


def mh_rejuvenate_delayed(poses, log_lik, log_prior, step, sweeps: int, rng: np.random.Generator,
                          log_l=None, log_p=None, yaw_jumps=(), jump_prob: float = 0.0):
    """Random-walk MH on the factorised target prior(x)·L(x) with delayed acceptance
    (Christen & Fox 2005): a proposal first passes min(1, prior'/prior) (cheap), and only then
    is its likelihood evaluated for min(1, L'/L). The acceptance probability is the product,
    so detailed balance holds for prior·L: q·min(p, p')·min(L, L') is symmetric. Saves the
    likelihood (render) of proposals the prior rejects, including all off-support ones.
    Optional symmetric mode jumps in yaw (``yaw_jumps``, ``jump_prob``) let chains cross
    between the modes of a near-symmetric pocket (not in the paper; off by default).

    Returns (poses, log_l, log_p, acceptance per sweep, likelihood evaluations per sweep).
    """
    x = np.array(poses, dtype=np.float64, copy=True)
    step = np.asarray(step, dtype=np.float64)
    lp = np.asarray(log_prior(x) if log_p is None else log_p, dtype=np.float64).copy()
    ll = np.asarray(log_lik(x) if log_l is None else log_l, dtype=np.float64).copy()
    rates, evals = [], []
    n = len(x)
    for _ in range(int(sweeps)):
        xp = _jump_proposal(x, step, rng, yaw_jumps, jump_prob)
        lpp = np.asarray(log_prior(xp), dtype=np.float64)
        lpp = np.where(np.isnan(lpp), -np.inf, lpp)
        with np.errstate(invalid="ignore"):
            d1 = lpp - lp
        u1, u2 = rng.uniform(size=n), rng.uniform(size=n)
        s1 = np.isfinite(lpp) & (np.log(u1) < np.where(np.isnan(d1), -np.inf, d1))
        accept = np.zeros(n, dtype=bool)
        idx = np.flatnonzero(s1)
        llp = np.full(len(idx), -np.inf)
        if len(idx):
            llp = np.asarray(log_lik(xp[idx]), dtype=np.float64)
            llp = np.where(np.isnan(llp), -np.inf, llp)
            with np.errstate(invalid="ignore"):
                d2 = llp - ll[idx]
            accept[idx] = np.log(u2[idx]) < np.where(np.isnan(d2), -np.inf, d2)
        acc_idx = np.flatnonzero(accept)
        x[acc_idx] = xp[acc_idx]
        lp[acc_idx] = lpp[acc_idx]
        ll[acc_idx] = llp[np.searchsorted(idx, acc_idx)]
        rates.append(float(np.mean(accept)))
        evals.append(int(len(idx)))
    return x, ll, lp, rates, evals


def _clean(log_L, n: int, name: str) -> tuple[np.ndarray, int]:
    """Likelihood output as (n,) float with NaN/+inf replaced by -inf; returns the bad count."""
    a = np.asarray(log_L, dtype=np.float64).reshape(-1)
    if a.shape != (n,):
        raise ObservationError(f"{name}.log_likelihood: expected shape ({n},), got {a.shape}")
    bad = np.isnan(a) | (a == np.inf)
    return np.where(bad, -np.inf, a), int(bad.sum())


class _Scaled:
    """β·L of a likelihood plugin (β = 1: the plugin itself)."""

    def __init__(self, lik, beta: float):
        self.lik, self.beta = lik, float(beta)

    def log_likelihood(self, poses, obs, action=None):
        out = self.lik.log_likelihood(poses, obs, action)
        return out if self.beta == 1.0 else self.beta * np.asarray(out, dtype=np.float64)


def mode_mean_pose(poses, W, bandwidth, radius, max_candidates: int = 128) -> np.ndarray:
    """Weighted mean (3,) of the particles near the belief's main mode: the mode is the
    particle of highest kernel density Σ_j W_j K(x_i | x_j) (Gaussian, σ = bandwidth, yaw
    wrapped) among ``max_candidates`` particles selected systematically by weight; the mean (circular in θ) is over particles with |Δx|, |Δy|, |Δθ| <= radius
    from it. For a unimodal belief this is ≈ the weighted mean; for a multimodal one (the yaw
    modes the vision phase leaves) it is not dragged between the modes."""
    from bctoolkit.core.pose import weighted_mean_pose

    C, Wc = compress_particles(poses, W)
    # candidates: a systematic weighted selection (equally spaced quantiles of the cumulative weight)
    u = (np.arange(min(max_candidates, len(C))) + 0.5) / min(max_candidates, len(C))
    cand = C[np.unique(np.minimum(np.searchsorted(np.cumsum(Wc) / Wc.sum(), u), len(C) - 1))]
    bw = np.asarray(bandwidth, dtype=np.float64)
    d = cand[:, None, :] - C[None, :, :]
    d[..., 2] = wrap_yaw(d[..., 2])
    dens = np.exp(-0.5 * np.sum((d / bw) ** 2, axis=-1)) @ Wc
    c = cand[int(np.argmax(dens))]
    P = np.asarray(poses, dtype=np.float64)
    dd = np.abs(P - c)
    dd[:, 2] = np.abs(wrap_yaw(P[:, 2] - c[2]))
    near = np.all(dd <= np.asarray(radius, dtype=np.float64), axis=1) & (np.asarray(W) > 0)
    return weighted_mean_pose(P[near], np.asarray(W)[near])


class _Product:
    """Σ_i β L(o_i | x, a_i) over the probes so far (the full contact-phase target's likelihood);
    -inf where any term is -inf (NaN/+inf cleaned per term)."""

    def __init__(self, lik, beta: float, probes: list[tuple]):
        self.lik, self.beta, self.probes = lik, float(beta), probes

    def log_likelihood(self, poses, obs=None, action=None):
        out = np.zeros(len(poses))
        for o, a in self.probes:
            term, _ = _clean(self.lik.log_likelihood(poses, o, a), len(poses), "joint_likelihood")
            out = out + term
        return self.beta * out if self.beta != 1.0 else out


@register("estimator", "smc")
class SMCEstimator(Estimator):
    """BayesContact SMC (vision SIR + MH, contact SIR; Eq. 12-16)."""

    Config = SMCConfig
    uses_contact = True
    _use_mh = True

    def __init__(self, cfg: _BaseConfig, task, depth_likelihood=None, joint_likelihood=None):
        self.cfg = cfg
        self.task = task
        self._depth = depth_likelihood
        self._joint = joint_likelihood
        self.bounds: PoseBounds | None = None
        self._rng: np.random.Generator | None = None
        self._poses: np.ndarray | None = None
        self._log_w: np.ndarray | None = None
        self.k = 0
        self.history: list[dict] = []
        self._vision_prior: tuple[np.ndarray, np.ndarray] | None = None  # b̂_γ centres, weights
        self._probes: list[tuple] = []  # (obs, action) of the contact phase so far

    # -- likelihoods (built lazily from the config so tests can inject synthetic ones)
    @property
    def depth_likelihood(self):
        if self._depth is None:
            self._depth = build("likelihood", self.cfg.depth_likelihood, self.task)
        return self._depth

    @property
    def joint_likelihood(self):
        """The contact-phase joint likelihood (Eq. 9); policies bind to it."""
        if self._joint is None:
            self._joint = build("likelihood", self.cfg.joint_likelihood, self.task)
        return self._joint

    # -- Estimator API
    def reset(self, bounds: PoseBounds, rng: np.random.Generator) -> None:
        if not isinstance(bounds, PoseBounds):
            raise ConfigError("SMC.reset bounds: expected a PoseBounds (e.g. task.bounds)")
        if not isinstance(rng, np.random.Generator):
            raise ConfigError("SMC.reset rng: expected a np.random.Generator (np.random.default_rng(seed))")
        self.bounds, self._rng = bounds, rng
        self._poses = self._log_w = None
        self.k = 0
        self.history = []
        self._vision_prior, self._probes = None, []

    def set_belief(self, belief: ParticleBelief) -> None:
        """Warm-start from a given particle belief (e.g. a stored vision posterior)."""
        self._require_reset()
        self._poses = np.array(belief.poses, dtype=np.float64)
        self._log_w = np.array(belief.log_w, dtype=np.float64)
        self._vision_prior, self._probes = None, []

    def belief(self) -> ParticleBelief:
        self._require_reset()
        if self._poses is None:  # b_0 is the uniform prior: represent it by uniform draws
            n = self.cfg.num_particles
            return ParticleBelief(self.bounds.sample(n, np.random.default_rng(0)), np.zeros(n))
        return ParticleBelief(self._poses, self._log_w)

    def estimate(self) -> np.ndarray:
        b = self.belief()
        if self.cfg.point_estimate == "map":
            return b.map()
        if self.cfg.point_estimate == "mode_mean":
            W = np.exp(b.log_w - logsumexp(b.log_w))
            return mode_mean_pose(b.poses, W / W.sum(), self.cfg.mode_bandwidth, self.cfg.mode_radius)
        return b.mean()

    def update(self, obs, action: ProbeAction | None = None) -> dict:
        self._require_reset()
        cfg = self.cfg
        if isinstance(obs, DepthObservation):
            phase, lik, name = "vision", self.depth_likelihood, "depth_likelihood"
            n, alpha, sigma, beta = cfg.num_particles, cfg.alpha, cfg.kernel_sigma, cfg.beta_depth
            sweeps = getattr(cfg, "mh_sweeps", 0) if self._use_mh else 0
            self._vision_prior, self._probes = None, []  # a later image restarts the recursion
        elif isinstance(obs, ContactObservation):
            phase, lik, name = "contact", self.joint_likelihood, "joint_likelihood"
            n = cfg.num_particles_contact or cfg.num_particles
            alpha, sigma, beta = cfg.alpha_contact, cfg.kernel_sigma_contact, cfg.beta_contact
            sweeps = getattr(cfg, "mh_sweeps_contact", 0) if self._use_mh else 0
            action = obs.action if action is None else action
            if cfg.contact_target == "full":
                return self._contact_full(obs, action, lik, beta, n, alpha, sigma, sweeps)
        else:
            raise ObservationError(
                f"SMC.update obs: expected a DepthObservation or ContactObservation, got {type(obs).__name__}"
            )
        return self._sir_step(phase, obs, action, _Scaled(lik, beta), name, n, alpha, sigma, sweeps)

    def _contact_full(self, obs, action, lik, beta, n, alpha, sigma, sweeps) -> dict:
        """Contact update with the full static-pose target b̂_γ(x) Π_{i≤k} β L(o_i | x, a_i)."""
        if not self._probes and self._poses is not None:  # first probe: freeze b̂_γ
            W = np.exp(self._log_w - logsumexp(self._log_w))
            self._vision_prior = compress_particles(self._poses, W / W.sum())
        self._probes.append((obs, action))
        bounds, vp = self.bounds, self._vision_prior

        def log_prior_fn(x):
            lp0 = bounds.log_density(x)
            if vp is None:
                return lp0
            return kernel_mixture_log_density(x, vp[0], vp[1], sigma) + np.where(np.isfinite(lp0), 0.0, -np.inf)

        return self._sir_step("contact", obs, action, _Product(lik, beta, list(self._probes)),
                              "joint_likelihood", n, alpha, sigma, sweeps, log_prior_fn=log_prior_fn)

    # -- one SIR (+ MH) step
    def _sir_step(self, phase, obs, action, lik, name, n, alpha, sigma, sweeps, log_prior_fn=None) -> dict:
        cfg, rng, bounds = self.cfg, self._rng, self.bounds
        t: dict[str, float] = {}
        prev = None
        if self._poses is not None:
            W_prev = np.exp(self._log_w - logsumexp(self._log_w))
            prev = (self._poses, W_prev / W_prev.sum())
        prop = ExploreExploitProposal(bounds, sigma, alpha)
        t0 = time.perf_counter()
        draw = prop.sample(n, rng, *(prev if prev else (None, None)))
        t["propose"] = time.perf_counter() - t0

        def log_L_of(x):
            a, _ = _clean(lik.log_likelihood(x, obs, action), len(x), name)
            return a

        t0 = time.perf_counter()
        log_L, n_bad = _clean(lik.log_likelihood(draw.poses, obs, action), n, name)
        t["likelihood"] = time.perf_counter() - t0
        log_p0 = bounds.log_density(draw.poses)
        if log_prior_fn is not None:
            log_prior = log_prior_fn(draw.poses)
        else:
            log_prior = log_p0 if prev is None else draw.log_mix + np.where(np.isfinite(log_p0), 0.0, -np.inf)
        if cfg.weight_correction:
            log_w = log_L + log_prior - draw.log_pi
        else:
            log_w = log_L + np.where(np.isfinite(log_p0), 0.0, -np.inf)
        log_w = np.where(np.isnan(log_w), -np.inf, log_w)
        poses = draw.poses
        degenerate = None
        if not np.any(np.isfinite(log_w)):
            msg = (f"SMC {phase} update k={self.k + 1}: all {n} importance weights are zero or NaN "
                   f"({n_bad} NaN/+inf from {name}); re-exploring from the uniform over the bounds (α = 1)")
            warnings.warn(msg, DegenerateWeightsWarning, stacklevel=3)
            log.warning(msg)
            degenerate = "reexplored"
            prev = None
            poses = bounds.sample(n, rng)
            t0 = time.perf_counter()
            log_L, n_bad2 = _clean(lik.log_likelihood(poses, obs, action), n, name)
            t["likelihood"] += time.perf_counter() - t0
            n_bad += n_bad2
            log_prior = bounds.log_density(poses)
            log_w = log_L.copy()  # log p_0 - log U = 0 on the support
            if log_prior_fn is not None:  # full contact target: its prior over the uniform draws
                log_prior = log_prior_fn(poses)
                log_w = log_L + log_prior - bounds.log_density(poses)
                log_w = np.where(np.isnan(log_w), -np.inf, log_w)
            if not np.any(np.isfinite(log_w)):
                msg = (f"SMC {phase} update k={self.k + 1}: re-exploration is degenerate too; "
                       "the belief is reset to uniform draws over the bounds with equal weights")
                warnings.warn(msg, DegenerateWeightsWarning, stacklevel=3)
                log.warning(msg)
                degenerate = "reset_to_prior"
                log_w = np.zeros(n)
                log_L = np.zeros(n)
        log_evidence = float(logsumexp(log_w) - np.log(n))
        W = np.exp(log_w - logsumexp(log_w))
        W /= W.sum()
        ess_pre = float(1.0 / np.sum(W * W))

        t0 = time.perf_counter()
        resampled = cfg.resample_when == "always" or ess_pre < cfg.ess_threshold * n
        if resampled:
            A = resampling.resample(cfg.resampling, W, n, rng)
            poses, log_L, log_prior = poses[A], log_L[A], log_prior[A]
            log_w = np.zeros(n)
        t["resample"] = time.perf_counter() - t0

        acc: list[float] = []
        evals: list[int] = []
        t0 = time.perf_counter()
        if sweeps > 0 and degenerate != "reset_to_prior":
            poses, acc, evals = self._mh(poses, log_L, log_prior, prev, sigma, log_L_of, sweeps,
                                         log_prior_fn)
        t["mh"] = time.perf_counter() - t0

        self._poses, self._log_w = poses, log_w
        self.k += 1
        Wn = np.exp(log_w - logsumexp(log_w))
        diag = {
            "k": self.k, "phase": phase, "num_particles": int(n), "alpha": float(alpha),
            "ess_pre_resample": ess_pre, "ess": float(1.0 / np.sum((Wn / Wn.sum()) ** 2)),
            "resampled": bool(resampled), "log_evidence": log_evidence,
            "mh_sweeps": int(sweeps), "mh_acceptance": acc,
            "mh_acceptance_mean": float(np.mean(acc)) if acc else None,
            "mh_likelihood_evals": evals,
            "explored_fraction": float(np.mean(draw.explored)),
            "likelihood_bad": n_bad, "degenerate": degenerate,
            "unique_particles": int(len(np.unique(poses, axis=0))),
            "timings": t,
        }
        self.history.append(diag)
        return diag

    def _mh(self, poses, log_L, log_prior, prev, sigma, log_L_of, sweeps, log_prior_fn=None):
        cfg, bounds = self.cfg, self.bounds
        posterior = (cfg.mh_target == "posterior" and prev is not None) or log_prior_fn is not None

        def log_prior_of(x):
            if log_prior_fn is not None:
                return log_prior_fn(x)
            lp0 = bounds.log_density(x)
            if not posterior:
                return lp0
            return kernel_mixture_log_density(x, prev[0], prev[1], sigma) + np.where(np.isfinite(lp0), 0.0, -np.inf)

        lp0 = log_prior if posterior else bounds.log_density(poses)
        x, _, _, acc, evals = mh_rejuvenate_delayed(poses, log_L_of, log_prior_of, cfg.mh_step, sweeps,
                                                    self._rng, log_l=log_L, log_p=lp0,
                                                    yaw_jumps=cfg.mh_yaw_jumps, jump_prob=cfg.mh_jump_prob)
        return x, acc, evals

    def _require_reset(self):
        if self.bounds is None:
            raise BctoolkitError(f"{type(self).__name__}: call reset(bounds, rng) before using the estimator")


@register("estimator", "pf")
class PFEstimator(SMCEstimator):
    """BCv-PF: the BayesContact SMC without MH moves."""

    Config = PFConfig
    _use_mh = False
