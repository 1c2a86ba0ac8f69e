"""Adaptive-tempering SMC for the static-pose target p(x) · Π_i L_i(x)^β_i.

The pose does not move, so after observations 1..m the posterior is the prior times every
likelihood so far. One update adds L_m through a ladder 0 = λ_0 < λ_1 < ... < λ_S = 1 on the
new factor (Chopin & Papaspiliopoulos 2020, ch. 17, the ``particles`` library's
AdaptiveTempering):

1. :func:`next_exponent`: the next λ by bisection, so that the ESS of the incremental weights
   exp((λ' - λ) ℓ) stays at ``ess_target``·N (λ' = 1 if that keeps it above);
2. reweight, resample (systematic);
3. :func:`full_target_mh`: MH sweeps invariant for the current tempered target
   log p(x) + Σ_{i<m} ℓ_i(x) + λ' ℓ_m(x), every earlier observation re-evaluated at the
   proposal (each particle caches its per-observation terms); with ``delayed`` the factors are
   tested one at a time (the prior first, then the newest observation), so a proposal rejected
   early costs no further likelihood evaluations (exact: each stage is a symmetric MH test).

The random walk's per-axis scale is the within-mode spread of the population (modes as in
:mod:`bctoolkit.core.modes`), times a factor adapted between sweeps towards 25 % acceptance;
yaw jumps come from the part's (near-)symmetry group (:func:`symmetry_jumps`). With registration
poses r_m (``MoveSettings.registration``, symmetry images included) the independence proposal is
:class:`RegistrationMixture` (1 - ε) q_pop + ε (1/M) Σ_m N(r_m, Σ_r), its density in the MH
ratio; a first draw from such a q_0 (``StaticTargetSMC.initial``) is tempered along the bridge
q_0^(1-λ) (p_0 L)^λ (:func:`reference_log_ratio`). See docs/decisions.md, 'Exact SMC: adaptive
tempering' and 'Exact SMC: yaw jumps'.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.special import logsumexp

from bctoolkit.core.modes import reduced_yaw, yaw_modes
from bctoolkit.core.pose import wrap_yaw
from bctoolkit.estimators.proposal import kernel_log_density

__all__ = ["TemperedParticles", "MoveSettings", "next_exponent", "ess_of", "full_target_mh",
           "symmetry_jumps", "within_mode_scale", "temper", "RegistrationMixture",
           "registration_centres", "reference_log_ratio"]

Factor = Callable[[np.ndarray], np.ndarray]  # poses (n, 3) -> β·log L (n,), NaN/+inf -> -inf


def ess_of(log_w) -> float:
    """ESS 1 / Σ W² of unnormalised log-weights (0 if none is finite)."""
    log_w = np.asarray(log_w, dtype=np.float64)
    if not np.any(np.isfinite(log_w)):
        return 0.0
    W = np.exp(log_w - logsumexp(log_w))
    return float(1.0 / np.sum(W * W))


def next_exponent(log_w, ell, lam: float, ess_target: float, iters: int = 60) -> float:
    """λ' ∈ (λ, 1]: 1 if ESS(log_w + (1 - λ) ℓ) >= ess_target·N, else the bisection root of
    ESS(log_w + (λ' - λ) ℓ) = ess_target·N (ℓ = the new factor's log-likelihood, -inf
    allowed)."""
    n = len(log_w)
    target = ess_target * n

    def ess_at(d):
        with np.errstate(invalid="ignore"):
            return ess_of(np.where(np.isneginf(ell), -np.inf, log_w + d * ell))

    if ess_at(1.0 - lam) >= target:
        return 1.0
    lo, hi = 0.0, 1.0 - lam
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if ess_at(mid) >= target:
            lo = mid
        else:
            hi = mid
    return lam + max(lo, 1e-12)


def symmetry_jumps(geometry, rtol: float, max_order: int = 4) -> np.ndarray:
    """The non-zero yaw jumps 2πk/n of the largest C_n (n a multiple of the part's exact order,
    n <= max_order) whose rotation by 2π/n maps the pocket profile onto itself up to a
    symmetric-difference area of ``rtol`` (0: the exact group only); a set closed under
    negation mod 2π."""
    from bctoolkit.geometry.symmetry import maps_onto_itself

    exact = max(1, int(geometry.symmetry_order))
    n = exact
    if rtol > 0:
        for m in range(max_order - max_order % exact, exact, -exact):
            if maps_onto_itself(geometry.pocket_profile, 2 * np.pi / m, rtol):
                n = m
                break
    return wrap_yaw(2 * np.pi * np.arange(1, n) / n)


@dataclass
class TemperedParticles:
    """Equal-or-weighted particles with each one's cached terms: log prior (N,) and the
    β-scaled log-likelihood of every observation so far (N, m)."""

    poses: np.ndarray
    log_w: np.ndarray
    log_prior: np.ndarray
    terms: np.ndarray

    def log_target(self, lams) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            return _nan_to_neginf(self.log_prior + self.terms @ np.asarray(lams, dtype=float))


@dataclass
class MoveSettings:
    """MH settings: sweeps per stage, the random walk's minimum std (m, m, rad), yaw jumps and
    their probability, delayed acceptance by factor, and the adapted scale factor."""

    sweeps: int
    min_step: np.ndarray
    max_step: np.ndarray
    jumps: np.ndarray
    jump_prob: float
    delayed: bool = True
    order: int = 1  # the group the jumps generate: within-mode spreads are taken modulo it
    independent_prob: float = 0.0  # share of independence proposals from the fitted mixture
    center: np.ndarray = field(default_factory=lambda: np.zeros(3))  # bounds centre
    scale: float = 2.38 / np.sqrt(3.0)
    intermediate_sweeps: int | None = None  # sweeps at stages λ < 1 (None: ``sweeps``)
    offset_max_step: np.ndarray | None = None  # (3,) or (4,): largest random-walk std of Δ
    # (and of the height offset h when particles carry it)
    registration: np.ndarray | None = None  # (M, 3) registration poses r_m (symmetry images in)
    registration_share: float = 0.0  # ε: share of the independence proposal drawn near r_m
    registration_sigma: np.ndarray | None = None  # (3,) std of the components N(r_m, Σ_r)
    stats: dict = field(default_factory=lambda: {"acceptance": [], "evals": 0})


def _nan_to_neginf(a) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    return np.where(np.isnan(a), -np.inf, a)


def within_mode_scale(poses, order: int) -> np.ndarray:
    """Pooled within-mode std (3,) of an equally weighted population: x, y and the yaw
    residual about each yaw mode's mean (modes modulo C_order)."""
    P = np.asarray(poses, dtype=np.float64)
    n = len(P)
    ms = yaw_modes(P, np.full(n, 1.0 / n), order)
    var = np.zeros(3)
    for i, m in enumerate(ms.modes):
        sel = ms.labels == i
        d = P[sel] - m.mean
        d[:, 2] = reduced_yaw(P[sel, 2] - m.mean[2], order)
        var += np.sum(d * d, axis=0) / n
    return np.sqrt(var)


@dataclass(frozen=True)
class MixtureProposal:
    """An independence proposal fitted to the population: one Gaussian per yaw mode (mean,
    covariance × ``inflate``², yaw wrapped: the density sums the images θ + 2πn) plus a
    defensive uniform over the bounds (``eps``); its exact log-density enters the MH ratio."""

    means: np.ndarray  # (K, 3)
    chols: np.ndarray  # (K, 3, 3)
    log_w: np.ndarray  # (K,) component weights (without eps)
    eps: float
    lo: np.ndarray
    hi: np.ndarray

    @classmethod
    def fit(cls, poses, lo, hi, min_step, inflate: float = 1.5, eps: float = 0.05):
        P = np.asarray(poses, dtype=np.float64)
        ms = yaw_modes(P, np.full(len(P), 1.0 / len(P)), 1)
        means, chols, w = [], [], []
        for i, m in enumerate(ms.modes):
            d = P[ms.labels == i] - m.mean
            d[:, 2] = wrap_yaw(d[:, 2])
            C = (d.T @ d) / max(len(d) - 1, 1) * inflate**2 + np.diag(np.asarray(min_step) ** 2)
            means.append(m.mean)
            chols.append(np.linalg.cholesky(C))
            w.append(m.mass)
        return cls(np.array(means), np.array(chols), np.log(np.array(w)), float(eps),
                   np.asarray(lo, dtype=float), np.asarray(hi, dtype=float))

    def sample(self, n: int, rng) -> np.ndarray:
        k = rng.choice(len(self.means), size=n, p=np.exp(self.log_w))
        x = self.means[k] + np.einsum("nij,nj->ni", self.chols[k], rng.standard_normal((n, 3)))
        u = rng.uniform(size=n) < self.eps
        x[u] = self.lo + rng.uniform(size=(int(u.sum()), 3)) * (self.hi - self.lo)
        x[:, 2] = wrap_yaw(x[:, 2])
        return x

    def log_density(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        out = []
        for mu, L, lw in zip(self.means, self.chols, self.log_w, strict=True):
            d = x - mu
            d[:, 2] = wrap_yaw(d[:, 2])
            img = d[:, None, :] + np.array([0.0, 0.0, 2 * np.pi])[None, None] * np.arange(
                -2, 3)[None, :, None]
            z = np.linalg.solve(L, img.reshape(-1, 3).T).T.reshape(len(x), 5, 3)
            lk = -0.5 * np.sum(z * z, axis=-1) - 1.5 * np.log(2 * np.pi) - np.sum(
                np.log(np.diag(L)))
            out.append(lw + logsumexp(lk, axis=1))
        inside = np.all((x >= self.lo) & (x <= self.hi), axis=1)
        log_u = np.where(inside, -np.sum(np.log(self.hi - self.lo)), -np.inf)
        return np.logaddexp(np.log1p(-self.eps) + logsumexp(np.array(out), axis=0),
                            np.log(self.eps) + log_u)


@dataclass(frozen=True)
class RegistrationMixture:
    """The data-driven independence proposal q = (1 - ε) q_pop + ε (1/M) Σ_m N(x; r_m, Σ_r):
    the population's fitted mixture q_pop and one Gaussian (yaw wrapped) per registration
    pose r_m; its exact log-density enters the MH ratio (and, as q_0, the bridge's g)."""

    base: MixtureProposal | None  # None: the prior's sampler and density (the first draw)
    centres: np.ndarray  # (M, 3)
    sigma: np.ndarray  # (3,) Σ_r = diag(σ²) [m, m, rad]
    share: float  # ε

    def sample(self, n: int, rng, base_sample=None) -> np.ndarray:
        """n draws: a share ε from the registration components, the rest from ``base``
        (or ``base_sample(n, rng)``)."""
        x = self.base.sample(n, rng) if base_sample is None else base_sample(n, rng)
        near = rng.uniform(size=n) < self.share
        k = rng.integers(len(self.centres), size=int(near.sum()))
        xr = self.centres[k] + rng.standard_normal((len(k), 3)) * self.sigma
        xr[:, 2] = wrap_yaw(xr[:, 2])
        x[near, :3] = xr
        return x

    def log_density(self, x, base_log_density=None) -> np.ndarray:
        """log q(x) for poses x (n, 3) (``base_log_density`` replaces ``base``'s)."""
        x = np.asarray(x, dtype=np.float64)[:, :3]
        lb = self.base.log_density(x) if base_log_density is None else base_log_density(x)
        lk = kernel_log_density(x[:, None, :], self.centres[None], self.sigma)
        lr = logsumexp(lk, axis=1) - np.log(len(self.centres))
        with np.errstate(divide="ignore"):
            return np.logaddexp(np.log1p(-self.share) + lb, np.log(self.share) + lr)


def registration_centres(poses, jumps) -> np.ndarray:
    """Registration poses r (M, 3) and their images r + (0, 0, J) under the yaw jumps J of
    the part's (near-)symmetry group: (M (1 + len(jumps)), 3)."""
    r = np.atleast_2d(np.asarray(poses, dtype=np.float64))
    img = [r] + [r + np.array([0.0, 0.0, j]) for j in np.asarray(jumps, dtype=np.float64)]
    out = np.concatenate(img)
    out[:, 2] = wrap_yaw(out[:, 2])
    return out


def _propose(x, step, rng, jumps, jump_prob):
    """A random walk x + ε, or with probability ``jump_prob`` a pure yaw jump θ + J (J uniform
    over ``jumps``, closed under negation): a mixture of symmetric proposals."""
    xp = x + rng.standard_normal(x.shape) * step
    if jump_prob > 0 and len(jumps):
        jump = rng.uniform(size=len(x)) < jump_prob
        xp[jump] = x[jump]
        xp[jump, 2] += jumps[rng.integers(len(jumps), size=int(jump.sum()))]
    else:
        jump = np.zeros(len(x), dtype=bool)
    xp[:, 2] = wrap_yaw(xp[:, 2])
    return xp, jump


# MH move types; a factor of kind "vision" sees x + Δ, "contact" sees x (and the height offset
# h, which moves with x's random walks only), "full" both
RW, JUMP, INDEP, RIDGE, OFFSET, INDEP_RIDGE = 0, 1, 2, 3, 4, 5
_LEAVES = {"full": (), "vision": (RIDGE, INDEP_RIDGE), "contact": (OFFSET,),
           "reference": (OFFSET,)}  # moves each kind ignores ("reference": q_0 / p_0 on x)


def _propose_with_offset(P, step, offset_step, rng, mv: MoveSettings):
    """Proposals for augmented particles (x, Δ) (n, 6) or (x, Δ, h) (n, 7): x's random walk or
    yaw jump with Δ fixed, and a third each of the random walks replaced by a ridge move
    (x + ε, Δ − ε: the vision argument x + Δ unchanged) or a random walk of Δ alone; h takes a
    random-walk step with x's random walks and ridge moves (which re-score the probes anyway),
    never with Δ's; all symmetric."""
    x, d, h = P[:, :3], P[:, 3:6], P[:, 6:]
    xp, jump = _propose(x, step, rng, mv.jumps, mv.jump_prob)
    move = np.where(jump, JUMP, RW)
    kind = rng.integers(3, size=len(P))
    e = xp - x
    e[:, 2] = wrap_yaw(e[:, 2])
    dp = d.copy()
    ridge = (move == RW) & (kind == 1)
    dp[ridge] = d[ridge] - e[ridge]
    off = (move == RW) & (kind == 2)
    xp[off] = x[off]
    dp[off] = d[off] + rng.standard_normal((int(off.sum()), 3)) * offset_step[:3]
    move[ridge], move[off] = RIDGE, OFFSET
    if not h.shape[1]:
        return np.column_stack([xp, dp]), move
    hp = h.copy()
    with_x = (move == RW) | (move == RIDGE)
    hp[with_x, 0] = h[with_x, 0] + rng.standard_normal(int(with_x.sum())) * offset_step[3]
    return np.column_stack([xp, dp, hp]), move


def _independence(tp, xp, move, mixture, mv: MoveSettings, rng,
                  couple: bool = False) -> np.ndarray:
    """Replace a share of the non-jump proposals' x by mixture draws, Δ kept or, with
    ``couple``, moved with x so that x + Δ stays (an involution of (x, Δ, x'), unit Jacobian);
    returns log q(x) − log q(x') per particle (0 for the other moves)."""
    n = len(tp.poses)
    log_q = np.zeros(n)
    ind = (move != JUMP) & (rng.uniform(size=n) < mv.independent_prob / (1 - mv.jump_prob + 1e-12))
    if ind.any():
        xp[ind, :3] = mixture.sample(int(ind.sum()), rng)
        xp[ind, 3:] = tp.poses[ind, 3:]
        if couple:
            e = xp[ind, :3] - tp.poses[ind, :3]
            e[:, 2] = wrap_yaw(e[:, 2])
            xp[ind, 3:6] -= e
        both = mixture.log_density(np.concatenate([tp.poses[ind, :3], xp[ind, :3]]))
        log_q[ind] = both[: ind.sum()] - both[ind.sum():]
        move[ind] = INDEP_RIDGE if couple else INDEP
    return log_q


def _mh_sweep(tp: TemperedParticles, factors, lams, log_prior_fn, step, mv: MoveSettings,
              rng, mixture: MixtureProposal | RegistrationMixture | None = None, kinds=None,
              offset_step=None) -> tuple[float, float]:
    """One MH sweep in place on ``tp`` (equal weights); returns the acceptance rates of all
    proposals and of the random-walk ones. A factor is not re-evaluated under a move that
    leaves its argument unchanged (``kinds``)."""
    n = len(tp.poses)
    kinds = kinds or ["full"] * len(factors)
    if tp.poses.shape[1] == 3:
        xp, jump = _propose(tp.poses, step, rng, mv.jumps, mv.jump_prob)
        move = np.where(jump, JUMP, RW)
    else:
        xp, move = _propose_with_offset(tp.poses, step, offset_step, rng, mv)
    log_q = np.zeros(n)  # log q(x) - log q(x') of the independence proposals, 0 otherwise
    if mixture is not None:  # with Δ, probes' proposals keep the vision argument x + Δ
        couple = tp.poses.shape[1] > 3 and kinds[-1] == "contact"
        log_q = _independence(tp, xp, move, mixture, mv, rng, couple)
    lp_new = _nan_to_neginf(log_prior_fn(xp))
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(lp_new) & (np.log(rng.uniform(size=n))
                                    < _nan_to_neginf(lp_new - tp.log_prior + log_q))
    idx = np.flatnonzero(ok)
    new_terms = tp.terms.copy()
    delta = np.zeros(n)
    for j in range(len(factors) - 1, -1, -1):  # the newest observation first
        if not len(idx):
            break
        t = tp.terms[idx, j].copy()
        moved = ~np.isin(move[idx], _LEAVES[kinds[j]])
        if moved.any():
            t[moved] = _nan_to_neginf(factors[j](xp[idx[moved]]))
            if kinds[j] != "reference":  # the reference is no likelihood
                mv.stats["evals"] += int(moved.sum())
        new_terms[idx, j] = t
        with np.errstate(invalid="ignore"):
            d = np.where(moved, _nan_to_neginf(lams[j] * (t - tp.terms[idx, j])), 0.0)
        if mv.delayed:
            idx = idx[np.log(rng.uniform(size=len(idx))) < d]
        else:
            delta[idx] += d
    if not mv.delayed and len(idx):
        idx = idx[np.log(rng.uniform(size=len(idx))) < delta[idx]]
    tp.poses[idx], tp.log_prior[idx], tp.terms[idx] = xp[idx], lp_new[idx], new_terms[idx]
    rw = np.isin(move, (RW, RIDGE, OFFSET))
    return len(idx) / n, float(np.sum(rw[idx])) / max(int(rw.sum()), 1)


def full_target_mh(tp: TemperedParticles, factors, lams, log_prior_fn, mv: MoveSettings,
                   rng, sweeps: int | None = None, kinds=None) -> list[float]:
    """``mv.sweeps`` MH sweeps on the tempered full target; the scale factor adapts between
    sweeps (towards 25 % acceptance of the random-walk proposals, population-level).
    Returns the acceptance rates."""
    rates = []
    x = tp.poses[:, :3]
    base = np.clip(within_mode_scale(x, mv.order), mv.min_step, mv.max_step)
    base_d = lo_d = None
    if tp.poses.shape[1] > 3:  # Δ (and h: its least step that of x)
        lo_d = mv.min_step if tp.poses.shape[1] == 6 else np.r_[mv.min_step, mv.min_step[0]]
        base_d = np.clip(np.std(tp.poses[:, 3:], axis=0), lo_d, mv.offset_max_step)
    mixture = None
    if mv.independent_prob > 0:
        mixture = MixtureProposal.fit(x, -mv.max_step + mv.center, mv.max_step + mv.center,
                                      mv.min_step)
        if mv.registration is not None and len(mv.registration) and mv.registration_share > 0:
            mixture = RegistrationMixture(mixture, mv.registration, mv.registration_sigma,
                                          mv.registration_share)
    for _ in range(mv.sweeps if sweeps is None else sweeps):
        step = np.clip(mv.scale * base, mv.min_step, mv.max_step)
        step_d = None if base_d is None else np.clip(mv.scale * base_d, lo_d,
                                                     mv.offset_max_step)
        acc, acc_rw = _mh_sweep(tp, factors, lams, log_prior_fn, step, mv, rng, mixture,
                                kinds, step_d)
        rates.append(acc)
        mv.scale = float(np.clip(mv.scale * np.exp(2.0 * (acc_rw - 0.25)), 0.05, 5.0))
    mv.stats["acceptance"].extend(rates)
    return rates


def _resample(tp: TemperedParticles, n: int, rng) -> TemperedParticles:
    from bctoolkit.estimators.resampling import systematic

    W = np.exp(tp.log_w - logsumexp(tp.log_w))
    A = systematic(W, n, rng)
    return TemperedParticles(tp.poses[A].copy(), np.zeros(n), tp.log_prior[A].copy(),
                             tp.terms[A].copy())


def _ladder_ell(tp: TemperedParticles, m: int, bridged: bool) -> np.ndarray:
    """The log-ratio the ladder's exponent multiplies: ℓ_m, or ℓ_m − g on the bridge from the
    reference (-inf where either says the pose is impossible)."""
    ell = tp.terms[:, m - 1]
    if not bridged:
        return ell
    g = tp.terms[:, m]
    with np.errstate(invalid="ignore"):
        return np.where(np.isneginf(ell) | np.isposinf(g), -np.inf, ell - g)


def temper(tp: TemperedParticles, factors: list[Factor], log_prior_fn, mv: MoveSettings,
           rng, ess_target: float = 0.5, max_stages: int = 100,
           kinds=None, reference: Factor | None = None) -> tuple[TemperedParticles, dict]:
    """Bring the last factor in by adaptive tempering: ``tp.terms`` holds every factor's
    values at the particles (the last one's untempered). With ``reference`` g = log q_0 − log p_0
    (the particles drawn from q_0) the path is the bridge q_0^(1−λ) (p_0 Π L)^λ from q_0.
    Returns the particles at λ = 1 (equal weights) and the ladder's record (exponents, ESS
    before each resampling, log evidence)."""
    n, m = len(tp.poses), len(factors)
    kinds = list(kinds or ["full"] * m)
    bridged = reference is not None
    if bridged:
        tp.terms = np.column_stack([tp.terms, _nan_to_neginf(reference(tp.poses))])
        factors, kinds = list(factors) + [reference], kinds + ["reference"]
    lam, lams_hist, ess_hist, log_z = 0.0, [], [], 0.0
    while lam < 1.0:
        ell = _ladder_ell(tp, m, bridged)
        new = 1.0 if len(lams_hist) >= max_stages - 1 else next_exponent(
            tp.log_w, ell, lam, ess_target)
        with np.errstate(invalid="ignore"):
            inc = np.where(np.isneginf(ell), -np.inf, (new - lam) * ell)
        W = np.exp(tp.log_w - logsumexp(tp.log_w))
        log_z += float(logsumexp(inc, b=W))
        tp.log_w = _nan_to_neginf(tp.log_w + inc)
        ess_hist.append(ess_of(tp.log_w))
        lam = new
        lams_hist.append(lam)
        tp = _resample(tp, n, rng)
        if bridged and lam >= 1.0:  # the reference's exponent 1 − λ is 0 from here on
            tp.terms, factors, kinds, bridged = tp.terms[:, :m], factors[:m], kinds[:m], False
        lams = np.ones(tp.terms.shape[1])
        lams[m - 1] = lam
        if bridged:
            lams[m] = 1.0 - lam
        sweeps = mv.sweeps if lam >= 1.0 or mv.intermediate_sweeps is None else (
            mv.intermediate_sweeps)
        full_target_mh(tp, factors, lams, log_prior_fn, mv, rng, sweeps, kinds)
    return tp, {"exponents": lams_hist, "ess_stages": ess_hist, "log_evidence": log_z,
                "stages": len(lams_hist)}


def reference_log_ratio(q: RegistrationMixture, log_prior_x) -> Factor:
    """g(P) = log q_0(x) − log p_0(x) of the first draw's proposal q_0 (on the pose part of P;
    the offset Δ keeps its prior draw, so its density cancels); +inf off the prior's support."""

    def g(P):
        x = np.asarray(P, dtype=np.float64)[:, :3]
        lp = _nan_to_neginf(log_prior_x(x))
        with np.errstate(invalid="ignore"):
            return np.where(np.isneginf(lp), np.inf, q.log_density(x, log_prior_x) - lp)

    return g


class StaticTargetSMC:
    """The tempered sampler's state across updates: the prior, every observation's factor, the
    particles with their cached terms, and the random walk's adapted scale per phase."""

    def __init__(self, log_prior_fn, sample_prior: Callable[[int, np.random.Generator], np.ndarray],
                 ess_target: float, max_stages: int):
        self.log_prior_fn, self.sample_prior = log_prior_fn, sample_prior
        self.ess_target, self.max_stages = float(ess_target), int(max_stages)
        self.factors: list[Factor] = []
        self.kinds: list[str] = []  # per factor: "vision" (x + Δ), "contact" (x) or "full"
        self.tp: TemperedParticles | None = None
        # the first draw's proposal q_0 = (1 - ε) p_0(x) + ε (1/M) Σ_m N(x; r_m, Σ_r) and the
        # pose prior p_0(x) of its bridge (None: the first draw is from the prior)
        self.initial: RegistrationMixture | None = None
        self.log_prior_x: Factor | None = None
        self._reference: Factor | None = None  # g = log q_0 − log p_0 until the first update

    def _start(self, n: int, rng) -> None:
        if self.tp is None:
            if self.initial is None:
                x = self.sample_prior(n, rng)
            else:  # drawn from q_0; the first update tempers along the bridge from it
                x = self.initial.sample(n, rng, self.sample_prior)
                self._reference = reference_log_ratio(self.initial, self.log_prior_x)
            self.tp = TemperedParticles(x, np.zeros(n), _nan_to_neginf(self.log_prior_fn(x)),
                                        np.zeros((n, 0)))
        elif len(self.tp.poses) != n:  # another phase's N: resample to it
            self.tp = _resample(self.tp, n, rng)

    def _restart_from_prior(self, n: int, rng) -> bool:
        """All weights degenerate: the prior's draws weighted by every factor at once (one merged
        factor from then on); False if that is degenerate too (the factors are dropped)."""
        x = self.sample_prior(n, rng)
        merged_of = list(self.factors)

        def merged(p):
            return _nan_to_neginf(sum(f(p) for f in merged_of))

        t = merged(x)
        lp = _nan_to_neginf(self.log_prior_fn(x))
        self.kinds = ["full"]
        if not np.any(np.isfinite(t + lp)):
            self.factors, self.kinds = [], []
            self.tp = TemperedParticles(x, np.zeros(n), lp, np.zeros((n, 0)))
            return False
        self.factors = [merged]
        self.tp = TemperedParticles(x, np.zeros(n), lp, t[:, None])
        return True

    def add(self, factor: Factor, n: int, mv: MoveSettings, rng, kind: str = "full") -> dict:
        """Bring in one observation's factor; returns the record (``degenerate``: None,
        'reexplored' or 'reset_to_prior')."""
        self._start(n, rng)
        ell = _nan_to_neginf(factor(self.tp.poses))
        evals0 = mv.stats["evals"] + n
        mv.stats["evals"] = evals0
        self.factors.append(factor)
        self.kinds.append(kind)
        self.tp.terms = np.column_stack([self.tp.terms, ell])
        degenerate = None
        if not np.any(np.isfinite(ell + self.tp.log_w)):
            degenerate = "reexplored" if self._restart_from_prior(n, rng) else "reset_to_prior"
            mv.stats["evals"] += n * (len(self.factors) or 1)
        ladder = {"exponents": [], "ess_stages": [], "log_evidence": None, "stages": 0}
        reference, self._reference = self._reference, None
        if degenerate != "reset_to_prior":
            self.tp, ladder = temper(self.tp, self.factors, self.log_prior_fn, mv, rng,
                                     self.ess_target, self.max_stages, self.kinds,
                                     None if degenerate else reference)
        ladder["degenerate"] = degenerate
        return ladder

    def log_target(self) -> np.ndarray:
        return self.tp.log_target(np.ones(self.tp.terms.shape[1]))
