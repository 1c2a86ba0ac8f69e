"""BayesContact SMC (``smc``: the paper's BC / BCv-SMC) and its particle-filter variant
(``pf``, BCv-PF: the same without MH moves).

Every update k, for a depth image (vision phase, k ≤ γ) or a probe (contact phase, k > γ), is
one SIR step (:meth:`SMCEstimator._sir_step`), in the paper's order:

1. propose N particles from the explore–exploit mixture π_k of eq. 15 (:func:`propose`,
   :mod:`bctoolkit.estimators.proposal`); the uniform U over X for b_0 (α = 1);
2. log-weights, eq. 16 (vision, β·L_depth) and eq. 19 (contact, β·L_joint):
   log w = L + log p(x) - log π_k(x) (:func:`log_weights`); ``weight_correction: false`` is
   the paper's uncorrected variant log w = L (still 0 weight outside X);
3. recover from degenerate weights (every log w -inf or NaN): re-explore from U with prior p_0,
   and if that is degenerate too take the U draws with equal weights; either way a
   :class:`DegenerateWeightsWarning` and ``degenerate`` in the diagnostics, never a crash;
4. resample (``resampling``, systematic by default) always or when ESS/N < ``ess_threshold``;
5. rejuvenate: random-walk MH, eq. 17-18 (:func:`mh_rejuvenate_delayed`), ``mh_sweeps`` sweeps
   in the vision phase and ``mh_sweeps_contact`` (0, as in the paper) in the contact phase;
   MH moves particles and never changes the weights;
6. diagnostics and timings: the dict ``update`` returns (also kept in ``history``).

The belief is a :class:`~bctoolkit.core.belief.ParticleBelief` that keeps each particle's log
target density L + log p beside its weight, so ``point_estimate: map`` is the highest-density
particle even after resampling (when every weight is equal).

Deviations from the paper as written (configs/presets/paper.yaml turns all of them off; the
map of every deviation is docs/paper-map.md):

- the step's prior p is the kernel-smoothed previous belief b̂_{k-1} on X (the recursion of
  eq. 2), not p_0 (``step_prior: p0``; see docs/decisions.md, 'SMC: step prior b̂_{k-1}');
- ``beta_depth = 32`` scales the per-pixel-mean depth score (see docs/decisions.md,
  'SMC: beta_depth = 32');
- ``mh_jump_prob = 0.2``: MH also proposes symmetric yaw jumps (see docs/decisions.md,
  'SMC: mh_jump_prob = 0.2');
- MH targets the step's posterior L + log p, with delayed acceptance (see docs/decisions.md,
  'SMC: MH targets the step posterior');
- ``point_estimate = mode_mean``, not the weighted mean (see docs/decisions.md,
  'SMC: point_estimate = mode_mean');
- ``contact_target: full`` is offered besides the default recursion of eq. 19 (see
  docs/decisions.md, 'SMC: contact_target recursive, full optional').

``sampler: tempered`` replaces the whole SIR step by adaptive tempering on the full static-pose
target p_0 Π L_i^β with full-target MH moves (:mod:`bctoolkit.estimators.tempering`; see
docs/decisions.md, 'Exact SMC: adaptive tempering'); the default stays ``sir`` (see
docs/decisions.md, 'Exact SMC: default sampler').
"""

from __future__ import annotations

import logging
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator
from scipy.special import logsumexp

from bctoolkit.core.actions import PoseBounds, ProbeAction, check_reset_args
from bctoolkit.core.belief import ParticleBelief, normalise_log_weights
from bctoolkit.core.config import PluginConfig, PluginSection, build
from bctoolkit.core.errors import BctoolkitError, ConfigError, ObservationError
from bctoolkit.core.interfaces import Estimator
from bctoolkit.core.modes import symmetry_order, yaw_modes
from bctoolkit.core.observations import ContactObservation, DepthObservation
from bctoolkit.core.pose import distinct_rows, weighted_mean_pose, wrap_yaw
from bctoolkit.core.registry import register
from bctoolkit.estimators import resampling
from bctoolkit.estimators.calibration import OffsetPrior, apparent_poses
from bctoolkit.estimators.contact_proposal import contact_centres, contact_point, representatives
from bctoolkit.estimators.proposal import (
    ExploreExploitProposal,
    ProposalDraw,
    compress_particles,
    kernel_mixture_log_density,
)
from bctoolkit.estimators.registration import PlanarRegistration, RegistrationConfig
from bctoolkit.estimators.tempering import (
    MoveSettings,
    RegistrationMixture,
    StaticTargetSMC,
    registration_centres,
    symmetry_jumps,
)
from bctoolkit.likelihoods.insertion import InsertionOutcome

__all__ = ["SMCEstimator", "PFEstimator", "SMCConfig", "PFConfig", "StepSettings",
           "WeightedParticles", "propose", "log_weights", "smoothed_log_prior",
           "mh_rejuvenate_delayed", "mode_mean_pose", "DegenerateWeightsWarning",
           "on_distinct_rows"]

log = logging.getLogger(__name__)

LogDensity = Callable[[np.ndarray], np.ndarray]  # poses (n, 3) -> log density (n,)


class DegenerateWeightsWarning(RuntimeWarning):
    """All importance weights were zero or NaN; the SMC re-explored from the uniform."""


def _sigma3(v, name):
    a = [float(x) for x in v]
    if len(a) != 3 or not all(np.isfinite(x) and x > 0 for x in a):
        raise ValueError(f"{name}: expected 3 positive numbers [σ_x (m), σ_y (m), σ_θ (rad)]")
    return a


def _check_jumps(jumps):
    J = np.mod(np.asarray(jumps, dtype=np.float64), 2 * np.pi)
    for j in J:
        if not np.any(np.abs(wrap_yaw(J + j)) < 1e-9):
            raise ValueError(f"mh_yaw_jumps: {jumps} is not closed under negation (mod 2π); "
                             "the MH proposal must be symmetric, e.g. [1.5708, 3.1416, -1.5708]")
    return [float(x) for x in jumps]


_SEE = "see docs/decisions.md"


class _BaseConfig(PluginConfig):
    num_particles: int = Field(2000, gt=0, description="N in the vision phase")
    num_particles_contact: int | None = Field(
        None, gt=0, description="N in the contact phase; null: num_particles")
    alpha: float = Field(0.2, ge=0, le=1, description="exploration probability α of eq. 15, "
                         "vision phase (b_0 uses 1)")
    alpha_contact: float = Field(0.02, ge=0, le=1, description="α in the contact phase (near 0)")
    kernel_sigma: list[float] = Field(default_factory=lambda: [1e-3, 1e-3, 0.03],
                                      description="σ of K (m, m, rad), vision phase")
    kernel_sigma_contact: list[float] = Field(default_factory=lambda: [5e-4, 5e-4, 0.01],
                                              description="σ of K (m, m, rad), contact phase")
    resampling: str = Field("systematic",
                            description="systematic | multinomial | stratified | residual")
    resample_when: Literal["always", "ess"] = "always"
    ess_threshold: float = Field(0.5, ge=0, le=1,
                                 description="resample when ESS/N < this (resample_when=ess)")
    weight_correction: bool = Field(True, description="log p - log π correction of eq. 16/19; "
                                    "False: the paper's uncorrected variant")
    point_estimate: Literal["mean", "map", "mode_mean", "heaviest_mode"] = Field(
        "mode_mean", description="mean: weighted mean (circular in θ); map: particle of highest "
        "log posterior density (L + log p of the last step); mode_mean: weighted mean of the "
        "particles within mode_radius of the particle of highest kernel density "
        f"(mode_bandwidth), see mode_mean_pose ({_SEE}, 'SMC: point_estimate = mode_mean'); "
        "heaviest_mode: mode_mean within the yaw mode of most mass (modulo the part's "
        f"symmetry; {_SEE}, 'Probing: at the probe cap the point estimate can sit in a lighter "
        "mode')")
    mode_bandwidth: list[float] = Field(
        default_factory=lambda: [1e-3, 1e-3, 0.05],
        description="mode_mean: σ of the density kernel (m, m, rad)")
    mode_radius: list[float] = Field(default_factory=lambda: [2e-3, 2e-3, 0.2],
                                     description="mode_mean: |Δx|, |Δy|, |Δθ| of the particles "
                                     "averaged (m, m, rad)")
    beta_depth: float = Field(32.0, gt=0, description="likelihood scale β: the vision phase "
                              f"weights by β·L_depth (1: eq. 16 as written; {_SEE}, "
                              "'SMC: beta_depth = 32')")
    beta_contact: float = Field(1.0, gt=0, description="β of the contact phase: weights by "
                                "β·L_joint (1: eq. 19)")
    step_prior: Literal["smoothed", "p0"] = Field(
        "smoothed", description="the prior p of the weights log w = L + log p - log π_k after "
        "the first update: 'smoothed' (the kernel-smoothed previous belief b̂_{k-1}, the "
        "recursion of eq. 2) or 'p0' (eq. 16 / 19 as printed: log p_0)")
    contact_target: Literal["recursive", "full"] = Field(
        "recursive", description="contact-phase target: 'recursive' (eq. 19 as written: prior = "
        "the kernel-smoothed previous belief, which adds the kernel variance once per probe) or "
        "'full' (prior = the vision posterior b̂_γ smoothed once, times every probe's likelihood "
        f"so far; {_SEE}, 'SMC: contact_target recursive, full optional')")
    depth_likelihood: PluginSection("likelihood") = Field(
        default_factory=lambda: {"kind": "depth"}, description="vision-phase likelihood")
    joint_likelihood: PluginSection("likelihood") = Field(
        default_factory=lambda: {"kind": "joint"}, description="contact-phase likelihood")
    insertion_likelihood: PluginSection("likelihood") = Field(
        default_factory=lambda: {"kind": "insertion"},
        description="likelihood of an insertion's outcome (update_insertion)")
    insertion_candidates: int = Field(
        16, ge=1, description="insertion_pose: the estimate and up to this many particles "
        "(selected systematically by weight) are scored as retry poses")
    insertion_particles: int = Field(
        256, ge=1, description="insertion_pose: the predicted success is averaged over this "
        "many particles drawn systematically from the belief")

    _s = field_validator("kernel_sigma", "kernel_sigma_contact", "mode_bandwidth", "mode_radius")(
        classmethod(lambda cls, v, info: _sigma3(v, info.field_name)))

    @field_validator("resampling")
    @classmethod
    def _scheme(cls, v):
        if v not in resampling.SCHEMES:
            raise ValueError(f"unknown resampling scheme {v!r}; "
                             f"valid: {', '.join(sorted(resampling.SCHEMES))}")
        return v


class SMCConfig(_BaseConfig):
    """BayesContact SMC: SIR + MH rejuvenation in the vision phase, SIR in the contact phase."""

    kind: Literal["smc"] = "smc"
    mh_sweeps: int = Field(10, ge=0, description="MH sweeps after each vision update")
    mh_sweeps_contact: int = Field(0, ge=0,
                                   description="MH sweeps after each contact update (0: paper)")
    mh_step: list[float] = Field(default_factory=lambda: [5e-4, 5e-4, 0.01],
                                 description="std of the MH random walk of eq. 17 (m, m, rad)")
    mh_target: Literal["posterior", "likelihood"] = Field(
        "posterior", description="MH target: the step's posterior L + log p, or eq. 18 as "
        f"written, L + log p_0 ({_SEE}, 'SMC: MH targets the step posterior')")
    mh_jump_prob: float = Field(0.2, ge=0, le=1, description="probability of a yaw mode jump "
                                f"per MH proposal (0: eq. 17 only; {_SEE}, "
                                "'SMC: mh_jump_prob = 0.2')")
    mh_yaw_jumps: list[float] = Field(default_factory=lambda: [np.pi / 2, np.pi, -np.pi / 2],
                                      description="yaw jumps [rad], closed under negation")
    mh_sweeps_insertion: int = Field(5, ge=0, description="MH sweeps after an insertion "
                                     "update (update_insertion)")

    sampler: Literal["sir", "tempered"] = Field(
        "tempered", description="sir: one SIR step per update (eq. 15-19, the paper's schedule, "
        "with the options above); tempered: adaptive tempering on the full static-pose target "
        "p_0 Π L_i^β with full-target MH at every stage (estimators/tempering.py; "
        f"{_SEE}, 'Exact SMC: adaptive tempering')")
    ess_target: float = Field(0.5, gt=0, lt=1, description="tempered: the next exponent keeps "
                              "the ESS at this fraction of N (bisection)")
    tempered_sweeps: int = Field(5, ge=0, description="tempered: MH sweeps per tempering stage, "
                                 "vision phase")
    tempered_sweeps_contact: int = Field(3, ge=0, description="tempered: MH sweeps per "
                                         "tempering stage, contact phase")
    tempered_sweeps_intermediate: int | None = Field(
        2, ge=0, description="tempered: MH sweeps at the stages before the last (λ < 1) of "
        "each update; null: tempered_sweeps (the last stage always runs tempered_sweeps)")
    vision_offset: bool = Field(
        True, description="tempered: carry the hand-eye calibration error as a nuisance planar "
        "offset Δ of the vision likelihood (vision frames see x + Δ, probes x), "
        "Δ ~ N(0, J Σ Jᵀ) from hand_eye_sigma_* at the vision camera "
        f"(estimators/calibration.py; {_SEE}, 'Calibration: the hand-eye offset as a nuisance')")
    hand_eye_sigma_translation: float = Field(0.003, ge=0, description="vision_offset: "
                                              "hand-eye calibration std per axis [m] (twice a "
                                              f"typical residual; {_SEE}, 'Calibration: "
                                              "hand-eye at 2× nominal')")
    hand_eye_sigma_rotation: float = Field(0.01, ge=0, description="vision_offset: hand-eye "
                                           "calibration std per axis [rad]")
    height_offset: bool = Field(
        False, description="tempered (with vision_offset; sir: unused): carry the part's "
        "apparent height "
        "offset h in the robot's frame (arm accuracy, table, part and peg tolerances) as a "
        "nuisance of the probes, h ~ N(0, height_sigma²), one per episode; probes are scored "
        f"with the part raised by h ({_SEE}, 'Calibration: the height offset as a nuisance')")
    height_sigma: float = Field(0.002, gt=0, description="height_offset: prior std of h [m]")
    contact_proposal: bool = Field(
        False, description="tempered: after each probe in contact, move the population's most "
        "frequent poses so that the contact model's predicted contact point lands on the "
        "localised one (one Gauss-Newton step, estimators/contact_proposal.py) and mix "
        "Gaussians there into the contact phase's independence proposal, its density in the MH "
        f"ratio (the target is unchanged; {_SEE}, 'Proposals: contact-driven centres')")
    contact_proposal_seeds: int = Field(16, ge=1, description="contact_proposal: "
                                        "representative poses per probe")
    contact_proposal_share: float = Field(0.1, gt=0, lt=1, description="contact_proposal: "
                                          "share ε of the independence proposal drawn there")
    contact_proposal_sigma: list[float] = Field(
        default_factory=lambda: [1e-3, 1e-3, 0.02], description="contact_proposal: std of each "
        "component (m, m, rad)")
    tempered_min_step: list[float] = Field(
        default_factory=lambda: [2e-5, 2e-5, 5e-4], description="tempered: smallest random-walk "
        "std (m, m, rad); the step is the population's within-mode spread times an adapted "
        "factor")
    independent_prob: float = Field(
        0.6, ge=0, le=1, description="tempered: share of MH proposals drawn independently from a "
        "Gaussian mixture fitted to the population (one component per yaw mode, covariance × "
        "1.5², 5 % uniform), its density in the MH ratio; 0: random walk and jumps only")
    tempered_max_stages: int = Field(100, ge=1, description="tempered: at most this many stages "
                                     "per update (the last one jumps to λ = 1)")
    mh_delayed: bool = Field(True, description="tempered: test the prior, then each "
                             "observation's factor (newest first) in turn, so an early "
                             "rejection saves the later likelihood evaluations (exact); false: "
                             "one MH test on the whole target")
    jump_group: Literal["near_symmetry", "symmetry", "list"] = Field(
        "near_symmetry", description="tempered: yaw jumps from the part's near-symmetry group "
        "(the largest C_n whose rotation maps the pocket profile onto itself within "
        "near_symmetry_rtol), its exact group (task.geometry.symmetry), or mh_yaw_jumps "
        f"({_SEE}, 'Exact SMC: yaw jumps')")
    near_symmetry_rtol: float = Field(0.25, ge=0, lt=1, description="jump_group near_symmetry: "
                                      "relative symmetric-difference area allowed")
    registration_proposal: bool = Field(
        False, description="tempered: register each depth frame (the planar multi-start ICP "
        "of the planar_icp baseline) and mix its pose and symmetry images into the independence "
        "proposal, q = (1 - ε) q_pop + ε (1/M) Σ_m N(x; r_m, Σ_r), its density in the MH ratio "
        "(the target is unchanged)")
    registration_share: float = Field(0.1, gt=0, lt=1, description="registration_proposal: ε, "
                                      "the share of the independence proposal drawn near the "
                                      "registration poses")
    registration_share_initial: float = Field(
        0.0, ge=0, lt=1, description="registration_proposal: the share ε₀ of the first update's "
        "initial draw taken near the first frame's registration poses, q_0 = (1 - ε₀) p_0 + ε₀ "
        "(1/M) Σ N(r_m, Σ_r), that update tempering along the bridge q_0^(1-λ) (p_0 L)^λ; 0: "
        "the prior's draws (the bridge loses mass balance between modes q_0 does not favour)")
    registration_sigma: list[float] = Field(
        default_factory=lambda: [2e-3, 2e-3, 0.05], description="registration_proposal: "
        "std of each registration component N(r_m, Σ_r) (m, m, rad)")
    registration: RegistrationConfig = Field(
        default_factory=RegistrationConfig, description="registration_proposal: the planar "
        "registration's settings (as the planar_icp baseline's)")

    _m = field_validator("mh_step", "tempered_min_step", "registration_sigma",
                         "contact_proposal_sigma")(
        classmethod(lambda cls, v, info: _sigma3(v, info.field_name)))
    _j = field_validator("mh_yaw_jumps")(classmethod(lambda cls, v: _check_jumps(v)))

    @model_validator(mode="after")
    def _move_mixture(self):
        if self.height_offset and self.sampler == "tempered" and not self.vision_offset:
            raise ValueError("height_offset: the height nuisance rides on the tempered "
                             "sampler's (x, Δ) particles; set vision_offset: true, or "
                             "height_offset: false")
        if self.sampler == "tempered" and self.mh_jump_prob + self.independent_prob > 1:
            raise ValueError(f"independent_prob: mh_jump_prob ({self.mh_jump_prob}) + "
                             f"independent_prob ({self.independent_prob}) must not exceed 1 "
                             "(the shares of the tempered sampler's MH proposals)")
        return self


class PFConfig(_BaseConfig):
    """Particle filter: the SMC without MH moves."""

    kind: Literal["pf"] = "pf"


# ----------------------------------------------------------------------------- MH kernel
def _jump_proposal(x, step, rng, yaw_jumps, jump_prob):
    """Eq. 17, x + ε, and with probability ``jump_prob`` also θ + J, J uniform over
    ``yaw_jumps`` (a set closed under negation mod 2π, so the proposal stays symmetric)."""
    xp = x + rng.standard_normal(x.shape) * step
    if jump_prob > 0 and len(yaw_jumps):
        J = np.asarray(yaw_jumps, dtype=np.float64)
        jump = rng.uniform(size=len(x)) < jump_prob
        xp[jump, 2] += J[rng.integers(len(J), size=int(jump.sum()))]
    xp[:, 2] = wrap_yaw(xp[:, 2])
    return xp


def _nan_to_neginf(a) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    return np.where(np.isnan(a), -np.inf, a)


def _log_accept(log_u, delta) -> np.ndarray:
    """log u < Δ log target, with an undefined Δ (-inf - -inf = NaN) rejected."""
    return log_u < np.where(np.isnan(delta), -np.inf, delta)


def mh_rejuvenate_delayed(poses, log_lik, log_prior, step, sweeps: int, rng: np.random.Generator,
                          log_l=None, log_p=None, yaw_jumps=(), jump_prob: float = 0.0):
    """Random-walk MH (eq. 17-18) on the factorised target prior(x)·L(x) with delayed acceptance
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
        lp_new = _nan_to_neginf(log_prior(xp))
        with np.errstate(invalid="ignore"):
            d_prior = lp_new - lp
        u_prior, u_lik = rng.uniform(size=n), rng.uniform(size=n)
        passed = np.isfinite(lp_new) & _log_accept(np.log(u_prior), d_prior)
        accept = np.zeros(n, dtype=bool)
        idx = np.flatnonzero(passed)
        ll_new = np.full(len(idx), -np.inf)
        if len(idx):
            ll_new = _nan_to_neginf(log_lik(xp[idx]))
            with np.errstate(invalid="ignore"):
                d_lik = ll_new - ll[idx]
            accept[idx] = _log_accept(np.log(u_lik[idx]), d_lik)
        acc_idx = np.flatnonzero(accept)
        x[acc_idx] = xp[acc_idx]
        lp[acc_idx] = lp_new[acc_idx]
        ll[acc_idx] = ll_new[np.searchsorted(idx, acc_idx)]
        rates.append(float(np.mean(accept)))
        evals.append(int(len(idx)))
    return x, ll, lp, rates, evals


# ----------------------------------------------------------------------------- SIR pieces
def _clean(log_L, n: int, name: str) -> tuple[np.ndarray, int]:
    """Likelihood output as (n,) float with NaN/+inf replaced by -inf; returns the bad count."""
    a = np.asarray(log_L, dtype=np.float64).reshape(-1)
    if a.shape != (n,):
        raise ObservationError(f"{name}.log_likelihood: expected shape ({n},), got {a.shape}")
    bad = np.isnan(a) | (a == np.inf)
    return np.where(bad, -np.inf, a), int(bad.sum())


def _on_support(log_p0) -> np.ndarray:
    """0 where log p_0 is finite (inside X), -inf outside."""
    return np.where(np.isfinite(log_p0), 0.0, -np.inf)


class _Scaled:
    """β·L of a likelihood plugin (β = 1: the plugin itself)."""

    def __init__(self, lik, beta: float):
        self.lik, self.beta = lik, float(beta)

    def log_likelihood(self, poses, obs, action=None, **kw):
        out = self.lik.log_likelihood(poses, obs, action, **kw)
        return out if self.beta == 1.0 else self.beta * np.asarray(out, dtype=np.float64)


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


@dataclass(frozen=True)
class StepSettings:
    """What one SIR step uses besides the observation: the phase, its β-scaled likelihood
    (``likelihood_name``: the config field, for messages), N, α and σ_K of eq. 15, the MH
    sweeps, and the full contact target's prior (None: b̂_{k-1}, or p_0 for b_0)."""

    phase: Literal["vision", "contact", "insertion"]
    likelihood: Any  # .log_likelihood(poses (N, 3), obs, action) -> (N,)
    likelihood_name: str
    num_particles: int
    alpha: float
    kernel_sigma: list[float]
    mh_sweeps: int
    log_prior_fn: LogDensity | None = None

    def log_likelihood(self, poses, obs, action) -> tuple[np.ndarray, int]:
        """β·L (N,) with NaN/+inf -> -inf, and how many outputs were NaN/+inf."""
        out = self.likelihood.log_likelihood(poses, obs, action)
        return _clean(out, len(poses), self.likelihood_name)


@dataclass(frozen=True)
class WeightedParticles:
    """One SIR step's particles (N, 3) with β·L, the step's log prior and the log-weight (N,)
    of each, and the count of NaN/+inf likelihood outputs."""

    poses: np.ndarray
    log_L: np.ndarray
    log_prior: np.ndarray
    log_w: np.ndarray
    n_bad: int


@dataclass(frozen=True)
class _Rejuvenated:
    """Particles after the MH sweeps, with their log target and the per-sweep statistics."""

    poses: np.ndarray
    log_target: np.ndarray  # L + log p of the chains' target (N,)
    acceptance: list[float]
    likelihood_evals: list[int]


def propose(bounds: PoseBounds, prev: tuple[np.ndarray, np.ndarray] | None, step: StepSettings,
            rng: np.random.Generator) -> ProposalDraw:
    """N draws from π_k of eq. 15, α U(X) + (1-α) Σ_j W_j K(x | x_j) around the previous
    particles and weights ``prev``; the uniform U when there is none (b_0)."""
    centres, W = prev if prev else (None, None)
    proposal = ExploreExploitProposal(bounds, step.kernel_sigma, step.alpha)
    return proposal.sample(step.num_particles, rng, centres, W)


def log_weights(log_L, log_prior, log_pi, log_p0, corrected: bool = True) -> np.ndarray:
    """Log importance weights (N,) of eq. 16 (vision, L = β·L_depth) and eq. 19 (contact,
    L = β·L_joint): log w = L + log p(x) - log π_k(x), with p the step's prior. Uncorrected
    (``weight_correction: false``): log w = L inside X (log p_0 finite). NaN -> -inf."""
    if corrected:
        log_w = log_L + log_prior - log_pi
    else:
        log_w = log_L + _on_support(log_p0)
    return _nan_to_neginf(log_w)


def smoothed_log_prior(bounds: PoseBounds, belief: tuple[np.ndarray, np.ndarray] | None,
                       sigma) -> LogDensity:
    """log p of a step: log b̂(x) = log Σ_j W_j K(x | x_j) on X (-inf outside) for a weighted
    particle set ``belief`` = (x_j, W_j), or log p_0 when there is none."""
    if belief is None:
        return bounds.log_density
    centres, W = belief

    def log_b_hat(x):
        on_x = _on_support(bounds.log_density(x))
        return kernel_mixture_log_density(x, centres, W, sigma) + on_x

    return log_b_hat


def _with_offset(log_prior, sample, off: OffsetPrior, height_sigma: float | None = None):
    """The augmented prior over (x, Δ) (n, 6): p(x) · N(Δ; 0, Σ_Δ), or with ``height_sigma``
    over (x, Δ, h) (n, 7): times N(h; 0, σ_h²); and its sampler."""

    def log_prior6(P):
        P = np.asarray(P)
        lp = log_prior(P[:, :3]) + off.log_density(P[:, 3:6])
        if height_sigma is not None:
            z = P[:, 6] / height_sigma
            lp = lp - 0.5 * z * z - np.log(height_sigma * np.sqrt(2 * np.pi))
        return lp

    def sample6(n, rng):
        cols = [sample(n, rng), off.sample(n, rng)]
        if height_sigma is not None:
            cols.append(rng.standard_normal(int(n)) * height_sigma)
        return np.column_stack(cols)

    return log_prior6, sample6


def _tempered_factor(scaled, obs, action, name: str, offset: bool, height: bool = False):
    """One observation's factor for the tempered sampler and its kind: a vision frame under
    the offset nuisance sees x + Δ ("vision"); otherwise the factor sees x ("contact" when
    particles carry Δ, which it then ignores), and with ``height`` the probe is scored with the
    part raised by the particle's h (column 6)."""

    def log_lik(x, o=obs, a=action):
        return _clean(scaled.log_likelihood(x, o, a), len(x), name)[0]

    def log_lik_h(xh, o=obs, a=action):
        return _clean(scaled.log_likelihood(xh[:, :3], o, a, height=xh[:, 3]), len(xh),
                      name)[0]

    def factor(P):
        P = np.asarray(P)
        if offset:
            return on_distinct_rows(log_lik, apparent_poses(P))
        if height:
            return on_distinct_rows(log_lik_h, P[:, [0, 1, 2, 6]])
        return on_distinct_rows(log_lik, P[:, :3])

    return factor, "vision" if offset else "contact"


def _require_height_support(lik) -> None:
    """ConfigError unless the joint likelihood plugin takes the height offset (``height=``)."""
    import inspect

    params = inspect.signature(lik.log_likelihood).parameters
    if "height" not in params and not any(p.kind is p.VAR_KEYWORD for p in params.values()):
        raise ConfigError(f"estimator.height_offset: the joint likelihood plugin "
                          f"{type(lik).__name__} takes no height offset (log_likelihood(poses, "
                          "obs, action, height=h)); add it to the plugin or set "
                          "estimator.height_offset: false")


def on_distinct_rows(fn, x) -> np.ndarray:
    """fn (m, 3) -> (m,) evaluated once per distinct row of x (n, 3) (bytewise; first
    occurrences in order) and spread back to the n rows: resampled copies and their common
    proposals (yaw jumps of copies) share one evaluation. Every likelihood scores each pose
    on its own, so the values are those of fn(x)."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    if len(x) < 2:
        return fn(x)
    first, inv = distinct_rows(x)
    if len(first) == len(x):
        return fn(x)
    return fn(x[first])[inv]


def _offset_stats(P) -> dict:
    """Mean and std of the population's hand-eye offset Δ (m, m, rad) and height offset h
    (m), if it carries them."""
    if P.shape[1] <= 3:
        return {}
    out = {"vision_offset_mean": np.mean(P[:, 3:6], axis=0).tolist(),
           "vision_offset_std": np.std(P[:, 3:6], axis=0).tolist()}
    if P.shape[1] > 6:
        out.update(height_offset_mean=float(np.mean(P[:, 6])),
                   height_offset_std=float(np.std(P[:, 6])))
    return out


@contextmanager
def _timed(timings: dict[str, float], key: str) -> Iterator[None]:
    """Adds the wall time [s] of the block to ``timings[key]``."""
    t0 = time.perf_counter()
    try:
        yield
    finally:
        timings[key] = timings.get(key, 0.0) + time.perf_counter() - t0


def _degenerate(msg: str) -> None:
    warnings.warn(msg, DegenerateWeightsWarning, stacklevel=5)  # the caller of update()
    log.warning(msg)


def _systematic(C: np.ndarray, W: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Up to ``m`` distinct rows of C (K, 3) at equally spaced quantiles of the cumulative
    weight W (K,), and how many of the m quantiles fell on each."""
    u = (np.arange(m) + 0.5) / m
    idx = np.minimum(np.searchsorted(np.cumsum(W) / W.sum(), u), len(C) - 1)
    rows, count = np.unique(idx, return_counts=True)
    return C[rows], count.astype(np.float64)


def mode_mean_pose(poses, W, bandwidth, radius, max_candidates: int = 128) -> np.ndarray:
    """Weighted mean (3,) of the particles near the belief's main mode: the mode is the
    particle of highest kernel density Σ_j W_j K(x_i | x_j) (Gaussian, σ = bandwidth, yaw
    wrapped) among ``max_candidates`` particles selected systematically by weight; the mean
    (circular in θ) is over particles with |Δx|, |Δy|, |Δθ| <= radius from it. For a unimodal
    belief this is ≈ the weighted mean; for a multimodal one (the yaw modes the vision phase
    leaves) it is not dragged between the modes."""
    C, Wc = compress_particles(poses, W)
    # candidates: equally spaced quantiles of the cumulative weight (a systematic selection)
    m = min(max_candidates, len(C))
    u = (np.arange(m) + 0.5) / m
    cand = C[np.unique(np.minimum(np.searchsorted(np.cumsum(Wc) / Wc.sum(), u), len(C) - 1))]
    bw = np.asarray(bandwidth, dtype=np.float64)
    d = cand[:, None, :] - C[None, :, :]
    d[..., 2] = wrap_yaw(d[..., 2])
    density = np.exp(-0.5 * np.sum((d / bw) ** 2, axis=-1)) @ Wc
    mode = cand[int(np.argmax(density))]
    P = np.asarray(poses, dtype=np.float64)
    dist = np.abs(P - mode)
    dist[:, 2] = np.abs(wrap_yaw(P[:, 2] - mode[2]))
    near = np.all(dist <= np.asarray(radius, dtype=np.float64), axis=1) & (np.asarray(W) > 0)
    return weighted_mean_pose(P[near], np.asarray(W)[near])


def heaviest_mode_particles(poses, W, order: int) -> tuple[np.ndarray, np.ndarray]:
    """The particles (k, 3) and normalised weights (k,) of the yaw mode of most mass, yaw
    modulo C_order (:func:`bctoolkit.core.modes.yaw_modes`)."""
    P = np.asarray(poses, dtype=np.float64)
    ms = yaw_modes(P, W, order)
    sel = ms.labels == 0
    Ws = np.asarray(W, dtype=np.float64)[sel]
    return P[sel], Ws / Ws.sum()


# ----------------------------------------------------------------------------- estimator
@register("estimator", "smc")
class SMCEstimator(Estimator):
    """BayesContact SMC: vision SIR + MH, contact SIR (eq. 15-19)."""

    Config = SMCConfig
    uses_contact = True

    def __init__(self, cfg: _BaseConfig, task, depth_likelihood=None, joint_likelihood=None):
        self.cfg = cfg
        self.task = task
        self._depth = depth_likelihood
        self._joint = joint_likelihood
        self.bounds: PoseBounds | None = None
        self._rng: np.random.Generator | None = None
        self._belief: ParticleBelief | None = None  # None: b_0, the uniform prior
        self.k = 0
        self.history: list[dict] = []
        self._vision_prior: tuple[np.ndarray, np.ndarray] | None = None  # b̂_γ centres, weights
        self._probes: list[tuple] = []  # (obs, action) of the contact phase so far
        self._tempered: StaticTargetSMC | None = None  # sampler: tempered
        self._offset: OffsetPrior | None = None  # vision_offset: the hand-eye offset prior
        self._moves: dict[str, MoveSettings] = {}
        self._insertion = None  # the insertion likelihood, built on first use
        self._registration: PlanarRegistration | None = None  # registration_proposal
        self._reg_poses: list[np.ndarray] = []  # the frames' registration poses so far

    # -- likelihoods (built lazily from the config so tests can inject synthetic ones)
    @property
    def depth_likelihood(self):
        if self._depth is None:
            self._depth = build("likelihood", self.cfg.depth_likelihood, self.task)
        return self._depth

    @property
    def joint_likelihood(self):
        """The contact-phase joint likelihood (eq. 12); policies bind to it."""
        if self._joint is None:
            self._joint = build("likelihood", self.cfg.joint_likelihood, self.task)
        return self._joint

    # -- Estimator API
    def reset(self, bounds: PoseBounds, rng: np.random.Generator) -> None:
        check_reset_args("SMC", bounds, rng)
        self.bounds, self._rng = bounds, rng
        self._belief = None
        self.k = 0
        self.history = []
        self._vision_prior, self._probes = None, []
        self._tempered = None
        self._registration, self._reg_poses = None, []

    def set_belief(self, belief: ParticleBelief) -> None:
        """Warm-start from a given particle belief (e.g. a stored vision posterior)."""
        self._require_reset()
        if not isinstance(belief, ParticleBelief):
            raise ConfigError("SMC.set_belief: expected a ParticleBelief, "
                              f"got {type(belief).__name__}")
        self._belief = belief
        self._vision_prior, self._probes = None, []
        self._tempered = None

    def belief(self) -> ParticleBelief:
        self._require_reset()
        if self._belief is None:  # b_0 is the uniform prior: represent it by uniform draws
            n = self.cfg.num_particles
            return ParticleBelief(self.bounds.sample(n, np.random.default_rng(0)), np.zeros(n))
        return self._belief

    def estimate(self) -> np.ndarray:
        b = self.belief()
        if self.cfg.point_estimate == "map":
            return b.map()
        if self.cfg.point_estimate in ("mode_mean", "heaviest_mode"):
            # normalised through logsumexp, not b.weights (max-shifted): the two differ in the
            # last bits, and this estimate is kept bit-identical to the recorded sweeps
            W = np.exp(b.log_w - logsumexp(b.log_w))
            W, P = W / W.sum(), b.poses
            if self.cfg.point_estimate == "heaviest_mode":
                P, W = heaviest_mode_particles(P, W, symmetry_order(self.task))
            return mode_mean_pose(P, W, self.cfg.mode_bandwidth, self.cfg.mode_radius)
        return b.mean()

    def update(self, obs, action: ProbeAction | None = None) -> dict:
        self._require_reset()
        if getattr(self.cfg, "sampler", "sir") == "tempered":
            return self._tempered_update(obs, action)
        if isinstance(obs, DepthObservation):
            self._vision_prior, self._probes = None, []  # a later image restarts the recursion
            return self._sir_step(obs, action, self._vision_settings())
        if isinstance(obs, ContactObservation):
            action = obs.action if action is None else action
            return self._sir_step(obs, action, self._contact_settings(obs, action))
        raise ObservationError("SMC.update obs: expected a DepthObservation or "
                               f"ContactObservation, got {type(obs).__name__}")

    # -- an insertion's outcome as evidence (HasInsertionUpdate)
    @property
    def insertion_likelihood(self):
        """log p(insertion outcome | x) (``insertion_likelihood``)."""
        if self._insertion is None:
            self._insertion = build("likelihood", self.cfg.insertion_likelihood, self.task)
        return self._insertion

    def update_insertion(self, pose, success: bool, reason: str = "") -> dict:
        """An insertion at planar pose u (3,) that succeeded or failed (jam, force limit) as an
        observation: one SIR step on L = log p(outcome | x, u) with the contact phase's N, α and
        kernel, prior b̂_{k-1} (also under ``contact_target: full``), ``mh_sweeps_insertion``
        MH sweeps; ``sampler: tempered`` adds L to its full target."""
        self._require_reset()
        obs = InsertionOutcome(np.asarray(pose, dtype=np.float64).reshape(3), bool(success),
                               str(reason))
        lik = self.insertion_likelihood
        if getattr(self.cfg, "sampler", "sir") == "tempered":
            return self._tempered_insertion(obs, lik)
        cfg = self.cfg
        step = StepSettings("insertion", lik, "insertion_likelihood",
                            cfg.num_particles_contact or cfg.num_particles, cfg.alpha_contact,
                            cfg.kernel_sigma_contact, self._mh_sweeps("insertion"))
        return self._sir_step(obs, None, step)

    def _tempered_insertion(self, obs: InsertionOutcome, lik) -> dict:
        """``update_insertion`` of the tempered sampler: L joins p_0 Π L_i^β (contact moves)."""
        t0, cfg = time.perf_counter(), self.cfg
        n = cfg.num_particles_contact or cfg.num_particles
        if self._tempered is None:
            self._tempered = self._tempered_state()

        def factor(P, o=obs):  # the robot-frame outcome: x, never the vision offset Δ
            P = np.asarray(P)
            return _clean(lik.log_likelihood(P[:, :3], o), len(P), "insertion_likelihood")[0]

        rec = self._tempered.add(factor, n, self._moves["contact"], self._rng, "contact")
        st = self._tempered
        self._belief = ParticleBelief(st.tp.poses[:, :3].copy(), np.zeros(n), st.log_target())
        self.k += 1
        diag = {"k": self.k, "phase": "insertion", "sampler": "tempered",
                "num_particles": int(n), "ess": self._belief.ess,
                "log_evidence": rec["log_evidence"], "stages": rec["stages"],
                "degenerate": rec["degenerate"], "timings": {"total": time.perf_counter() - t0}}
        self.history.append(diag)
        return diag

    def insertion_pose(self) -> np.ndarray:
        """Where to insert (3,): of the point estimate and up to ``insertion_candidates``
        particles (selected systematically by weight), the pose of highest predicted success
        Σ_i W_i P(success | x_i, u) over ``insertion_particles`` systematic draws (the estimate
        when none is higher)."""
        b = self.belief()
        C, Wc = compress_particles(b.poses, b.weights)
        cand, _ = _systematic(C, Wc, self.cfg.insertion_candidates)
        cand = np.vstack([self.estimate()[None], cand])
        P, count = _systematic(C, Wc, self.cfg.insertion_particles)
        p = self.insertion_likelihood.success_probability(P, count, cand)
        return cand[int(np.argmax(p))].copy()

    # -- the step settings of each phase
    def _mh_sweeps(self, phase: str) -> int:
        if phase == "insertion":
            return self.cfg.mh_sweeps_insertion
        return self.cfg.mh_sweeps if phase == "vision" else self.cfg.mh_sweeps_contact

    def _vision_settings(self) -> StepSettings:
        cfg = self.cfg
        return StepSettings("vision", _Scaled(self.depth_likelihood, cfg.beta_depth),
                            "depth_likelihood", cfg.num_particles, cfg.alpha, cfg.kernel_sigma,
                            self._mh_sweeps("vision"))

    def _contact_settings(self, obs, action) -> StepSettings:
        """Recursive target (eq. 19: prior b̂_{k-1}) or the full static-pose target
        b̂_γ(x) Π_{i≤k} β L(o_i | x, a_i), b̂_γ frozen at the first probe."""
        cfg = self.cfg
        n, sigma = cfg.num_particles_contact or cfg.num_particles, cfg.kernel_sigma_contact
        if cfg.contact_target == "recursive":
            lik, log_prior_fn = _Scaled(self.joint_likelihood, cfg.beta_contact), None
        else:
            if not self._probes and self._belief is not None:  # first probe: freeze b̂_γ
                self._vision_prior = compress_particles(self._belief.poses, self._belief.weights)
            self._probes.append((obs, action))
            lik = _Product(self.joint_likelihood, cfg.beta_contact, list(self._probes))
            log_prior_fn = smoothed_log_prior(self.bounds, self._vision_prior, sigma)
        return StepSettings("contact", lik, "joint_likelihood", n, cfg.alpha_contact, sigma,
                            self._mh_sweeps("contact"), log_prior_fn)

    # -- one SIR (+ MH) step
    def _sir_step(self, obs, action, step: StepSettings) -> dict:
        """Propose (eq. 15), weight (eq. 16 / 19), recover from degenerate weights, resample,
        rejuvenate (eq. 17-18), record the diagnostics."""
        timings: dict[str, float] = {}
        prev = None if self._belief is None else (self._belief.poses, self._belief.weights)
        with _timed(timings, "propose"):
            draw = propose(self.bounds, prev, step, self._rng)
        sample = self._weigh(draw, prev, obs, action, step, timings)
        degenerate = None
        if not np.any(np.isfinite(sample.log_w)):
            prev = None  # re-explored from U: the step's prior is p_0 (for MH as well)
            sample, degenerate = self._reexplore(sample, obs, action, step, timings)
        with _timed(timings, "resample"):
            sample, stats = self._resample(sample)
        with _timed(timings, "mh"):
            if step.mh_sweeps > 0 and degenerate != "reset_to_prior":
                moved = self._rejuvenate(sample, prev, obs, action, step)
            else:
                moved = _Rejuvenated(sample.poses, sample.log_L + sample.log_prior, [], [])
        self._belief = ParticleBelief(moved.poses, sample.log_w, moved.log_target)
        self.k += 1
        diag = self._diagnostics(step, draw, sample, stats, moved, degenerate, timings)
        self.history.append(diag)
        return diag

    def _weigh(self, draw: ProposalDraw, prev, obs, action, step: StepSettings,
               timings: dict[str, float]) -> WeightedParticles:
        """β·L of the draws and their log-weights (eq. 16 / 19) under the step's prior: the
        full target's, else p_0 for b_0 and b̂_{k-1} on X (π_k's mixture term) afterwards."""
        with _timed(timings, "likelihood"):
            log_L, n_bad = step.log_likelihood(draw.poses, obs, action)
        log_p0 = self.bounds.log_density(draw.poses)
        if step.log_prior_fn is not None:
            log_prior = step.log_prior_fn(draw.poses)
        else:
            p0 = prev is None or self.cfg.step_prior == "p0"
            log_prior = log_p0 if p0 else draw.log_mix + _on_support(log_p0)
        log_w = log_weights(log_L, log_prior, draw.log_pi, log_p0, self.cfg.weight_correction)
        return WeightedParticles(draw.poses, log_L, log_prior, log_w, n_bad)

    def _reexplore(self, failed: WeightedParticles, obs, action, step: StepSettings,
                   timings: dict[str, float]) -> tuple[WeightedParticles, str]:
        """Degenerate weights: N uniform draws over X weighted by L (prior p_0 = U), or by
        L·p/U for the full target; if those are degenerate too, equal weights (L := 0)."""
        n, bounds = step.num_particles, self.bounds
        _degenerate(f"SMC {step.phase} update k={self.k + 1}: all {n} importance weights are "
                    f"zero or NaN ({failed.n_bad} NaN/+inf from {step.likelihood_name}); "
                    "re-exploring from the uniform over the bounds (α = 1)")
        poses = bounds.sample(n, self._rng)
        with _timed(timings, "likelihood"):
            log_L, n_bad = step.log_likelihood(poses, obs, action)
        log_prior = bounds.log_density(poses)
        log_w = log_L.copy()  # log p_0 - log U = 0 on the support
        if step.log_prior_fn is not None:  # full contact target: its prior over the uniform draws
            log_prior = step.log_prior_fn(poses)
            log_w = _nan_to_neginf(log_L + log_prior - bounds.log_density(poses))
        degenerate = "reexplored"
        if not np.any(np.isfinite(log_w)):
            _degenerate(f"SMC {step.phase} update k={self.k + 1}: re-exploration is degenerate "
                        "too; the belief is reset to uniform draws over the bounds with equal "
                        "weights")
            degenerate = "reset_to_prior"
            log_w, log_L = np.zeros(n), np.zeros(n)
        return WeightedParticles(poses, log_L, log_prior, log_w, failed.n_bad + n_bad), degenerate

    def _resample(self, sample: WeightedParticles) -> tuple[WeightedParticles, dict]:
        """Evidence and ESS of the weighted set, then resampling (always, or when ESS/N is below
        ``ess_threshold``): the offspring carry their parent's L and prior, equal weights."""
        n, cfg = len(sample.log_w), self.cfg
        W = normalise_log_weights(sample.log_w)
        ess = float(1.0 / np.sum(W * W))
        stats = {"ess_pre_resample": ess,
                 "log_evidence": float(logsumexp(sample.log_w) - np.log(n)),
                 "resampled": bool(cfg.resample_when == "always" or ess < cfg.ess_threshold * n)}
        if stats["resampled"]:
            A = resampling.resample(cfg.resampling, W, n, self._rng)
            sample = WeightedParticles(sample.poses[A], sample.log_L[A], sample.log_prior[A],
                                       np.zeros(n), sample.n_bad)
        return sample, stats

    def _rejuvenate(self, sample: WeightedParticles, prev, obs, action,
                    step: StepSettings) -> _Rejuvenated:
        """``step.mh_sweeps`` sweeps of MH (eq. 17-18, with the yaw jumps) on the step's
        posterior L + log p (``mh_target: posterior``, always for the full target) or on
        L + log p_0 (``likelihood``: eq. 18 as written; also when the prior is p_0 anyway)."""
        cfg = self.cfg
        smoothed = prev is not None and cfg.step_prior == "smoothed"  # else the prior is p_0
        posterior = (cfg.mh_target == "posterior" and smoothed) or (
            step.log_prior_fn is not None)
        if step.log_prior_fn is not None:
            log_prior_of = step.log_prior_fn
        else:
            log_prior_of = smoothed_log_prior(self.bounds, prev if posterior else None,
                                              step.kernel_sigma)
        log_p = sample.log_prior if posterior else self.bounds.log_density(sample.poses)
        x, log_l, log_p, acc, evals = mh_rejuvenate_delayed(
            sample.poses, lambda p: step.log_likelihood(p, obs, action)[0], log_prior_of,
            cfg.mh_step, step.mh_sweeps, self._rng, log_l=sample.log_L, log_p=log_p,
            yaw_jumps=cfg.mh_yaw_jumps, jump_prob=cfg.mh_jump_prob)
        return _Rejuvenated(x, log_l + log_p, acc, evals)

    def _diagnostics(self, step: StepSettings, draw: ProposalDraw, sample: WeightedParticles,
                     stats: dict, moved: _Rejuvenated, degenerate: str | None,
                     timings: dict[str, float]) -> dict:
        """The JSON-able per-step record ``update`` returns (timings in s)."""
        acc = moved.acceptance
        return {
            "k": self.k, "phase": step.phase, "num_particles": int(step.num_particles),
            "alpha": float(step.alpha), "ess_pre_resample": stats["ess_pre_resample"],
            "ess": self._belief.ess, "resampled": stats["resampled"],
            "log_evidence": stats["log_evidence"],
            "mh_sweeps": int(step.mh_sweeps), "mh_acceptance": acc,
            "mh_acceptance_mean": float(np.mean(acc)) if acc else None,
            "mh_likelihood_evals": moved.likelihood_evals,
            "explored_fraction": float(np.mean(draw.explored)),
            "likelihood_bad": sample.n_bad, "degenerate": degenerate,
            "unique_particles": int(len(np.unique(moved.poses, axis=0))),
            "timings": timings,
        }

    # -- the tempered sampler (sampler: tempered)
    def _yaw_jumps(self) -> np.ndarray:
        """The jump set of ``jump_group`` (mh_yaw_jumps without a task geometry)."""
        cfg, geom = self.cfg, getattr(self.task, "geometry", None)
        if cfg.jump_group == "list" or geom is None:
            return np.asarray(cfg.mh_yaw_jumps, dtype=np.float64)
        rtol = cfg.near_symmetry_rtol if cfg.jump_group == "near_symmetry" else 0.0
        return symmetry_jumps(geom, rtol)

    def _offset_prior(self, obs) -> OffsetPrior | None:
        """The hand-eye offset's prior at the vision camera (the first depth frame's X_WC, else
        the task's nominal vision pose), or None without ``vision_offset``."""
        cfg, task = self.cfg, self.task
        if not cfg.vision_offset:
            return None
        if task is None:
            raise ConfigError("estimator.vision_offset: the hand-eye offset needs the task's "
                              "camera and hole height (the estimator was built without a task); "
                              "build it with a task or set vision_offset: false")
        X_WC = obs.X_WC if isinstance(obs, DepthObservation) else task.observe_X_WC()
        c = 0.5 * (self.bounds.lo + self.bounds.hi)
        p_WO = np.array([c[0], c[1], task.hole_z])
        return OffsetPrior.from_hand_eye(X_WC, p_WO, cfg.hand_eye_sigma_rotation,
                                         cfg.hand_eye_sigma_translation)

    def _height_sigma(self) -> float | None:
        """σ_h [m] of the height offset's prior, or None without ``height_offset``."""
        return self.cfg.height_sigma if self.cfg.height_offset else None

    def _offset_max_step(self, off: OffsetPrior | None) -> np.ndarray | None:
        """Largest random-walk std of the nuisances: 4 prior stds of Δ (and of h)."""
        if off is None:
            return None
        if self._height_sigma() is None:
            return 4 * off.std
        return np.r_[4 * off.std, 4 * self._height_sigma()]

    def _tempered_state(self, obs=None) -> StaticTargetSMC:
        """The sampler's state, created at the first update: prior p_0 (or the kernel-smoothed
        belief given to ``set_belief``), times the offset prior with ``vision_offset``; one
        MoveSettings per phase."""
        cfg, b = self.cfg, self.bounds
        if self._belief is None:
            log_prior, sample = b.log_density, b.sample
        else:
            given = self._belief
            log_prior = smoothed_log_prior(b, (given.poses, given.weights), cfg.kernel_sigma)
            sample = lambda n, rng: given.sample(n, rng)  # noqa: E731
        self._offset = off = self._offset_prior(obs)
        log_prior_x = log_prior
        if off is not None:
            log_prior, sample = _with_offset(log_prior, sample, off, self._height_sigma())
        jumps = self._yaw_jumps()
        order = max(1, int(round(2 * np.pi / np.min(np.mod(jumps, 2 * np.pi))))) if len(
            jumps) else 1
        half = 0.5 * (b.hi - b.lo)
        self._moves = {ph: MoveSettings(sw, np.asarray(cfg.tempered_min_step), half, jumps,
                                        cfg.mh_jump_prob, cfg.mh_delayed, order,
                                        cfg.independent_prob, 0.5 * (b.lo + b.hi),
                                        intermediate_sweeps=cfg.tempered_sweeps_intermediate,
                                        offset_max_step=self._offset_max_step(off))
                       for ph, sw in (("vision", cfg.tempered_sweeps),
                                      ("contact", cfg.tempered_sweeps_contact))}
        st = StaticTargetSMC(log_prior, sample, cfg.ess_target, cfg.tempered_max_stages)
        st.log_prior_x = log_prior_x
        return st

    def register_frame(self, obs: DepthObservation) -> np.ndarray:
        """The frame's planar registration poses r (M, 3) of O in W (M = 0 when it fails): the
        planar_icp baseline's multi-start ICP (``registration``)."""
        if self.task is None:
            raise ConfigError("estimator.registration_proposal: the registration needs the "
                              "task's geometry (the estimator was built without a task); build "
                              "it with a task or set registration_proposal: false")
        if self._registration is None:
            self._registration = PlanarRegistration(self.cfg.registration, self.task)
            self._registration.reseed(self._rng)
        res = self._registration.register(obs, self.bounds)
        return res.pose[None, :] if res.ok and np.all(np.isfinite(res.pose)) else np.zeros((0, 3))

    def _add_registration(self, obs: DepthObservation) -> int:
        """Register a vision frame and make its pose (with the symmetry images under the yaw
        jumps) a component of the independence proposal of both phases and, with
        ``registration_share_initial``, of the first draw's q_0; returns the number of
        components."""
        cfg = self.cfg
        r = self.register_frame(obs)
        if len(r):
            self._reg_poses.append(r)
        if not self._reg_poses:
            return 0
        sigma = np.asarray(cfg.registration_sigma, dtype=np.float64)
        centres = registration_centres(np.concatenate(self._reg_poses),
                                       self._moves["vision"].jumps)
        for mv in self._moves.values():
            mv.registration, mv.registration_sigma = centres, sigma
            mv.registration_share = cfg.registration_share
        if self._tempered.tp is None and cfg.registration_share_initial > 0:
            self._tempered.initial = RegistrationMixture(None, centres, sigma,
                                                         cfg.registration_share_initial)
        return len(centres)

    def _add_contact_centres(self, obs, action) -> int:
        """The contact-driven centres of this probe (estimators/contact_proposal.py) as the
        contact phase's independence-proposal components (replacing the previous probe's);
        returns their number (0: none, the components of before stay)."""
        cfg, st = self.cfg, self._tempered
        lik = self.joint_likelihood
        if not (hasattr(lik, "evidence") and hasattr(lik, "model")):
            raise ConfigError("estimator.contact_proposal: the joint likelihood plugin "
                              f"{type(lik).__name__} has no contact evidence/model to snap to; "
                              "use kind: joint or set contact_proposal: false")
        if st.tp is None:
            return 0
        q = contact_point(lik.evidence.get(obs))
        if q is None:
            return 0
        x = representatives(st.tp.poses, cfg.contact_proposal_seeds)
        centres = contact_centres(lik.model, obs.action if action is None else action, q, x)
        if len(centres):
            mv = self._moves["contact"]
            mv.registration, mv.registration_share = centres, cfg.contact_proposal_share
            mv.registration_sigma = np.asarray(cfg.contact_proposal_sigma, dtype=np.float64)
        return len(centres)

    def _tempered_update(self, obs, action) -> dict:
        """One update of the tempered sampler: the observation's β·L joins the full target
        p_0 Π L_i^β, brought in by adaptive tempering with full-target MH moves."""
        cfg, t0 = self.cfg, time.perf_counter()
        if isinstance(obs, DepthObservation):
            phase, lik, beta, n = "vision", self.depth_likelihood, cfg.beta_depth, cfg.num_particles
            name = "depth_likelihood"
        elif isinstance(obs, ContactObservation):
            action = obs.action if action is None else action
            phase, lik, beta, name = "contact", self.joint_likelihood, cfg.beta_contact, (
                "joint_likelihood")
            n = cfg.num_particles_contact or cfg.num_particles
        else:
            raise ObservationError("SMC.update obs: expected a DepthObservation or "
                                   f"ContactObservation, got {type(obs).__name__}")
        if self._tempered is None:
            self._tempered = self._tempered_state(obs)
        height = phase == "contact" and cfg.height_offset
        if height:
            _require_height_support(lik)
        factor, kind = _tempered_factor(_Scaled(lik, beta), obs, action, name,
                                        self._offset is not None and phase == "vision", height)
        mv = self._moves[phase]
        evals0, acc0 = mv.stats["evals"], len(mv.stats["acceptance"])
        n_reg = None
        if phase == "vision" and cfg.registration_proposal:
            with _timed(reg_t := {}, "registration"):
                n_reg = self._add_registration(obs)
        n_con = None
        if phase == "contact" and cfg.contact_proposal:
            with _timed(con_t := {}, "contact_proposal"):
                n_con = self._add_contact_centres(obs, action)
        rec = self._tempered.add(factor, n, mv, self._rng, kind)
        if rec["degenerate"]:
            _degenerate(f"SMC {phase} update k={self.k + 1}: all {n} weights are zero or NaN "
                        f"({name}); {rec['degenerate']} from the prior")
        st = self._tempered
        self._belief = ParticleBelief(st.tp.poses[:, :3].copy(), np.zeros(n), st.log_target())
        self.k += 1
        acc = mv.stats["acceptance"][acc0:]
        diag = {"k": self.k, "phase": phase, "sampler": "tempered", "num_particles": int(n),
                "ess": self._belief.ess, "resampled": True, "log_evidence": rec["log_evidence"],
                "stages": rec["stages"], "exponents": rec["exponents"],
                "ess_stages": rec["ess_stages"], "degenerate": rec["degenerate"],
                "mh_sweeps": int(mv.sweeps), "mh_acceptance_mean":
                    float(np.mean(acc)) if acc else None, "mh_scale": mv.scale,
                "likelihood_evals_total": int(mv.stats["evals"] - evals0),
                "factors": len(st.factors), "yaw_jumps": mv.jumps.tolist(),
                "unique_particles": int(len(np.unique(st.tp.poses[:, :3], axis=0))),
                **_offset_stats(st.tp.poses),
                "timings": {"total": time.perf_counter() - t0}}
        if n_reg is not None:
            diag["registration_components"] = n_reg
            diag["timings"].update(reg_t)
        if n_con is not None:
            diag["contact_components"] = n_con
            diag["timings"].update(con_t)
        self.history.append(diag)
        return diag

    def _require_reset(self):
        if self.bounds is None:
            raise BctoolkitError(f"{type(self).__name__}: call reset(bounds, rng) before using "
                                 "the estimator")


@register("estimator", "pf")
class PFEstimator(SMCEstimator):
    """BCv-PF: the BayesContact SMC without MH moves."""

    Config = PFConfig

    def _mh_sweeps(self, phase: str) -> int:
        return 0
