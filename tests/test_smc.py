"""BayesContact SMC / PF against exact answers with synthetic likelihoods."""

import warnings

import numpy as np
import pytest
from scipy.special import logsumexp

from bctoolkit.core.actions import PoseBounds, ProbeAction
from bctoolkit.core.belief import ParticleBelief
from bctoolkit.core.config import build
from bctoolkit.core.errors import BctoolkitError, ConfigError, ObservationError
from bctoolkit.core.observations import (
    CameraIntrinsics,
    ContactObservation,
    DepthObservation,
    StopReason,
)
from bctoolkit.core.pose import wrap_yaw
from bctoolkit.core.registry import register
from bctoolkit.estimators.proposal import (
    ExploreExploitProposal,
    kernel_log_density,
    kernel_mixture_log_density,
    wrapped_normal_log_density,
)
from bctoolkit.estimators.smc import (
    DegenerateWeightsWarning,
    PFEstimator,
    SMCEstimator,
    mh_rejuvenate_delayed,
)

BOUNDS = PoseBounds(np.array([-0.01, -0.01, -np.pi]), np.array([0.01, 0.01, np.pi]))
INTR = CameraIntrinsics.from_fov(4, 4, 0.6)
DEPTH = DepthObservation(np.ones((4, 4)), INTR, np.eye(4))


ORIGIN = ProbeAction(0.0, 0.0, 0.0)


def contact_obs(action=ORIGIN):
    return ContactObservation(np.array([0.0]), np.zeros((1, 6)), np.eye(4)[None],
                              StopReason.MAX_DISPLACEMENT, action)


class GaussVM:
    """log L = -|xy - mu|² / (2 s²) + κ cos(θ - θ0): Gaussian × von Mises (unnormalised)."""

    def __init__(self, mu=(0.0, 0.0), s=0.002, theta0=0.0, kappa=2.0):
        self.mu, self.s, self.theta0, self.kappa = np.asarray(mu), s, theta0, kappa
        self.calls = []

    def log_likelihood(self, poses, obs, action=None):
        self.calls.append((len(poses), obs, action))
        d = poses[:, :2] - self.mu
        log_vm = self.kappa * np.cos(poses[:, 2] - self.theta0)
        return -0.5 * np.sum(d * d, axis=1) / self.s**2 + log_vm


def make(cls=SMCEstimator, lik=None, joint=None, seed=0, **cfg):
    cfg.setdefault("beta_depth", 1.0)  # the synthetic likelihoods are already in nats
    if cls is SMCEstimator:
        cfg.setdefault("sampler", "sir")  # these tests are about the paper's SIR + MH step
    est = cls(cls.Config(**cfg), None, depth_likelihood=lik, joint_likelihood=joint)
    est.reset(BOUNDS, np.random.default_rng(seed))
    return est


# ----------------------------------------------------------------------------- proposal
@pytest.mark.parametrize("sigma", [0.03, 0.5, 1.0, 3.0])
def test_wrapped_normal_integrates_to_one_and_matches_image_sum(sigma):
    t = np.linspace(-np.pi, np.pi, 40001)
    p = np.exp(wrapped_normal_log_density(t, sigma))
    assert np.trapezoid(p, t) == pytest.approx(1.0, abs=1e-6)
    n = np.arange(-8, 9)
    ref = (logsumexp(-0.5 * ((t[:, None] + 2 * np.pi * n) / sigma) ** 2, axis=1)
           - np.log(np.sqrt(2 * np.pi) * sigma))
    assert np.allclose(wrapped_normal_log_density(t, sigma), ref, atol=1e-9)
    # periodic: θ and θ + 2π have the same density
    assert np.allclose(wrapped_normal_log_density(t + 2 * np.pi, sigma), ref, atol=1e-9)


def test_mixture_density_matches_direct_sum():
    rng = np.random.default_rng(0)
    c = BOUNDS.sample(50, rng)
    W = rng.dirichlet(np.ones(50))
    x = BOUNDS.sample(40, rng)
    x[:3, 2], c[:3, 2] = np.pi - 1e-3, -np.pi + 1e-3  # across the yaw cut
    for sig in ([1e-3, 2e-3, 0.05], [3e-3, 3e-3, 1.2]):
        ref = logsumexp(kernel_log_density(x[:, None], c[None], sig) + np.log(W), axis=1)
        # float32 blocks
        assert np.allclose(kernel_mixture_log_density(x, c, W, sig), ref, atol=2e-5)
    # duplicates are merged with their weights summed
    assert np.allclose(kernel_mixture_log_density(x, np.repeat(c, 3, axis=0), np.repeat(W, 3), sig),
                       ref, atol=2e-5)


def test_proposal_samples_follow_its_density():
    """Histogram of 200k draws of π vs its density integrated over the bins."""
    rng = np.random.default_rng(1)
    c = np.array([[0.004, 0.0, 3.0], [-0.005, 0.003, -1.0]])
    W = np.array([0.3, 0.7])
    prop = ExploreExploitProposal(BOUNDS, [2e-3, 2e-3, 0.4], alpha=0.3)
    d = prop.sample(200_000, rng, c, W)
    inb = BOUNDS.contains(d.poses)
    assert abs(d.explored.mean() - 0.3) < 0.005
    # exact log density of the returned draws
    lp, _ = prop.log_density(d.poses[:100], c, W)
    assert np.allclose(lp, d.log_pi[:100])
    # θ-x histogram inside the bounds vs the density on a fine grid
    eb = [np.linspace(-0.01, 0.01, 5), np.linspace(-0.01, 0.01, 2), np.linspace(-np.pi, np.pi, 7)]
    H, _ = np.histogramdd(d.poses[inb], bins=eb)
    H = H / len(d.poses)
    g = [(e[:-1, None] + np.diff(e)[:, None] * (np.arange(12) + 0.5) / 12).ravel() for e in eb]
    X = np.stack(np.meshgrid(*g, indexing="ij"), -1).reshape(-1, 3)
    lp, _ = prop.log_density(X, c, W)
    cell = np.prod([np.diff(e)[0] / 12 for e in eb])
    P = (np.exp(lp) * cell).reshape(4, 12, 1, 12, 6, 12).sum(axis=(1, 3, 5))
    assert np.abs(H - P).sum() < 0.01


# ----------------------------------------------------------------------------- SIR vs grid
def _grid(eb, sub=6):
    g = [(e[:-1, None] + np.diff(e)[:, None] * (np.arange(sub) + 0.5) / sub).ravel() for e in eb]
    return np.stack(np.meshgrid(*g, indexing="ij"), -1).reshape(-1, 3)


def _tv(est_belief, log_p_grid, eb, sub=6):
    b = est_belief
    H, _ = np.histogramdd(b.poses, bins=eb, weights=b.weights)
    nb = [len(e) - 1 for e in eb]
    p = np.exp(log_p_grid - logsumexp(log_p_grid)).reshape(nb[0], sub, nb[1], sub, nb[2], sub)
    P = p.sum(axis=(1, 3, 5))
    return 0.5 * np.abs(H - P).sum()


EB = [np.linspace(-0.01, 0.01, 7), np.linspace(-0.01, 0.01, 7), np.linspace(-np.pi, np.pi, 7)]


def test_first_update_matches_exact_posterior_both_variants():
    """b_0 = uniform, α = 1: the correction is constant, posterior ∝ L p_0 on the grid."""
    lik = GaussVM(mu=(0.003, -0.004), s=0.003, theta0=2.5, kappa=1.5)
    X = _grid(EB)
    log_p = lik.log_likelihood(X, None)
    for corr in (True, False):
        est = make(PFEstimator, lik, num_particles=40_000, resample_when="ess", ess_threshold=0.0,
                   weight_correction=corr)
        est.update(DEPTH)
        assert _tv(est.belief(), log_p, EB) < 0.04


def test_sir_step_matches_exact_grid_posterior_and_uncorrected_fails():
    """One SIR step from a known weighted belief with α = 0.5. The target is
    L(x) b̂_{k-1}(x) on X; the uncorrected variant targets L π instead and must fail."""
    prev = ParticleBelief(np.array([[-0.006, -0.005, 0.5], [-0.002, 0.006, -2.0],
                                    [0.004, 0.0, 2.8]]),
                          np.log([0.5, 0.3, 0.2]))
    sigma = [3e-3, 3e-3, 0.6]
    lik = GaussVM(mu=(0.005, -0.004), s=0.003, theta0=1.5, kappa=1.5)
    X = _grid(EB)
    log_p = (lik.log_likelihood(X, None)
             + kernel_mixture_log_density(X, prev.poses, prev.weights, sigma))
    tv = {}
    for corr in (True, False):
        est = make(PFEstimator, lik, num_particles=60_000, alpha=0.5, kernel_sigma=sigma,
                   resample_when="ess", ess_threshold=0.0, weight_correction=corr, seed=3)
        est.set_belief(prev)
        d = est.update(DEPTH)
        assert not d["resampled"]
        tv[corr] = _tv(est.belief(), log_p, EB)
    assert tv[True] < 0.05, tv
    assert tv[False] > 0.25, tv


def test_gaussian_recursion_known_variance():
    """α = 0, Gaussian likelihood s, kernel σ_K: the posterior variance follows
    v_k = 1 / (1 / (v_{k-1} + σ_K²) + 1 / s²) with v_1 = s² (wide bounds: no truncation)."""
    s, sk = 0.002, 0.001
    lik = GaussVM(mu=(0.0, 0.0), s=s, kappa=0.0)
    wide = PoseBounds(np.array([-0.02, -0.02, -np.pi]), np.array([0.02, 0.02, np.pi]))
    est = PFEstimator(PFEstimator.Config(num_particles=10_000, alpha=0.0, beta_depth=1.0,
                                         kernel_sigma=[sk, sk, 0.1], point_estimate="mean"),
                      None, depth_likelihood=lik)
    est.reset(wide, np.random.default_rng(5))
    v = s**2
    for k in range(3):
        est.update(DEPTH)
        if k:
            v = 1.0 / (1.0 / (v + sk**2) + 1.0 / s**2)
        cov = est.belief().covariance()
        assert cov[0, 0] == pytest.approx(v, rel=0.08) and cov[1, 1] == pytest.approx(v, rel=0.08)
        assert np.allclose(est.estimate()[:2], 0.0, atol=1e-4)


# ----------------------------------------------------------------------------- MH
def _flat(p):
    return np.zeros(len(p))


def test_mh_leaves_known_target_invariant():
    """Flat prior, Gaussian × von Mises likelihood: every proposal passes the prior stage, so
    this is plain random-walk MH on L (eq. 18); the chains keep the target."""
    rng = np.random.default_rng(7)
    mu, s, th0, kappa = np.array([0.001, -0.002]), 0.001, 3.0, 2.0  # θ0 near the yaw cut
    lik = GaussVM(mu=mu, s=s, theta0=th0, kappa=kappa)
    n = 20_000
    x0 = np.column_stack([rng.normal(mu[0], s, n), rng.normal(mu[1], s, n),
                          wrap_yaw(rng.vonmises(th0, kappa, n))])
    x, ll, lp, acc, evals = mh_rejuvenate_delayed(
        x0, lambda p: lik.log_likelihood(p, None), _flat, [8e-4, 8e-4, 0.5], 15, rng)
    assert evals == [n] * 15  # a flat prior screens nothing out
    assert 0.2 < np.mean(acc) < 0.9
    assert np.mean(np.any(x != x0, axis=1)) > 0.9  # the chain moved
    assert np.allclose(ll, lik.log_likelihood(x, None)) and np.all(lp == 0.0)
    assert np.allclose(x[:, :2].mean(0), mu, atol=4 * s / np.sqrt(n) * 3)
    assert np.allclose(x[:, :2].std(0), s, rtol=0.03)
    z = np.mean(np.exp(1j * x[:, 2]))
    from scipy.special import i0, i1
    assert abs(np.angle(z) - th0) < 0.03 and abs(np.abs(z) - i1(kappa) / i0(kappa)) < 0.015


def test_delayed_acceptance_mh_leaves_factorised_target_invariant():
    """prior = von Mises in θ × support, likelihood = Gaussian in xy: same invariance, and
    the likelihood is evaluated only for proposals the prior lets through."""
    rng = np.random.default_rng(17)
    mu, s, th0, kappa = np.array([0.0, 0.001]), 0.0015, -3.0, 3.0
    n = 20_000
    x0 = np.column_stack([rng.normal(mu[0], s, n), rng.normal(mu[1], s, n),
                          wrap_yaw(rng.vonmises(th0, kappa, n))])
    log_lik = GaussVM(mu=mu, s=s, kappa=0.0)
    seen = []

    def ll(p):
        seen.append(len(p))
        return log_lik.log_likelihood(p, None)

    def lp(p):
        return kappa * np.cos(p[:, 2] - th0)

    x, l_, p_, acc, evals = mh_rejuvenate_delayed(x0, ll, lp, [1e-3, 1e-3, 0.6], 15, rng)
    assert seen[1:] == evals and all(e < n for e in evals)  # the prior screened some out
    assert np.allclose(l_, log_lik.log_likelihood(x, None)) and np.allclose(p_, lp(x))
    assert 0.2 < np.mean(acc) < 0.9
    assert np.allclose(x[:, :2].mean(0), mu, atol=1e-4)
    assert np.allclose(x[:, :2].std(0), s, rtol=0.03)
    z = np.mean(np.exp(1j * x[:, 2]))
    from scipy.special import i0, i1
    assert abs(wrap_yaw(np.angle(z) - th0)) < 0.03
    assert abs(np.abs(z) - i1(kappa) / i0(kappa)) < 0.015


def test_yaw_jumps_mix_between_modes_with_the_right_masses():
    """Target: two narrow yaw modes, 0.7 at θ = 0.5 and 0.3 at θ = 0.5 + π. From all chains in
    the first mode, random-walk MH stays there; symmetric jumps reach the 0.7 / 0.3 split."""
    rng = np.random.default_rng(21)
    k = 200.0

    def lp(p):
        return np.logaddexp(np.log(0.7) + k * np.cos(p[:, 2] - 0.5),
                            np.log(0.3) + k * np.cos(p[:, 2] - 0.5 - np.pi))

    def ll(p):
        return -0.5 * np.sum(p[:, :2] ** 2, axis=1) / 0.001**2

    n = 6000
    x0 = np.column_stack([rng.normal(0, 0.001, (n, 2)), 0.5 + rng.normal(0, 0.07, n)])
    far = []
    for prob in (0.0, 0.3):
        x, *_ = mh_rejuvenate_delayed(x0, ll, lp, [5e-4, 5e-4, 0.03], 40, rng,
                                      yaw_jumps=[np.pi / 2, np.pi, -np.pi / 2], jump_prob=prob)
        far.append(np.mean(np.abs(wrap_yaw(x[:, 2] - 0.5)) > np.pi / 2))
    assert far[0] == 0.0
    assert far[1] == pytest.approx(0.3, abs=0.03)
    with pytest.raises(Exception, match="closed under negation"):
        SMCEstimator.Config(mh_yaw_jumps=[np.pi / 2])


def test_mh_converges_from_wrong_start_and_respects_support():
    rng = np.random.default_rng(8)
    lik = GaussVM(mu=(0.008, 0.0), s=0.002, kappa=0.0)

    x, *_ = mh_rejuvenate_delayed(BOUNDS.sample(4000, rng), lambda p: lik.log_likelihood(p, None),
                                  BOUNDS.log_density, [2e-3, 2e-3, 0.3], 150, rng)
    assert np.all(BOUNDS.contains(x))
    # truncated normal mean on [-0.01, 0.01] with mu = 0.008, s = 0.002
    from scipy.stats import truncnorm
    m = truncnorm((-0.01 - 0.008) / 0.002, (0.01 - 0.008) / 0.002, 0.008, 0.002).mean()
    assert x[:, 0].mean() == pytest.approx(m, abs=1.5e-4)


def test_rejuvenation_does_not_change_weights():
    lik = GaussVM(mu=(0.002, 0.001), s=0.002, theta0=1.0, kappa=2.0)
    prev = ParticleBelief(np.array([[0.0, 0.0, 0.5], [0.003, 0.001, 1.2]]), np.log([0.7, 0.3]))
    kw = dict(num_particles=3000, alpha=0.3, resample_when="ess", ess_threshold=0.0, seed=11)
    smc, pf = make(SMCEstimator, lik, mh_sweeps=5, **kw), make(PFEstimator, lik, **kw)
    for est in (smc, pf):
        est.set_belief(prev)
    d = smc.update(DEPTH)
    pf.update(DEPTH)
    assert not d["resampled"] and d["ess"] < 2900  # a non-trivially weighted set
    assert np.array_equal(smc.belief().log_w, pf.belief().log_w)
    assert not np.allclose(smc.belief().poses, pf.belief().poses)
    assert len(d["mh_acceptance"]) == 5 and all(0 < a < 1 for a in d["mh_acceptance"])


def test_smc_mh_targets_the_step_posterior():
    """With MH, the estimate stays consistent with the analytic recursion mean."""
    lik = GaussVM(mu=(0.004, -0.003), s=0.002, theta0=-2.0, kappa=3.0)
    est = make(SMCEstimator, lik, num_particles=1500, mh_sweeps=3, seed=2, point_estimate="mean")
    for _ in range(3):
        d = est.update(DEPTH)
    assert d["phase"] == "vision" and d["mh_acceptance_mean"] > 0.1
    e = est.estimate()
    assert np.allclose(e[:2], [0.004, -0.003], atol=2.5e-4) and abs(wrap_yaw(e[2] + 2.0)) < 0.05


# ----------------------------------------------------------------------------- degenerate
class Flaky:
    """Returns all-NaN (``bad == "nan"``) or all -inf once when armed, or always."""

    def __init__(self, bad=None, always=False):
        self.bad, self.always = bad, always

    def log_likelihood(self, poses, obs, action=None):
        if self.bad:
            out = np.full(len(poses), np.nan if self.bad == "nan" else -np.inf)
            if not self.always:
                self.bad = None
            return out
        return -0.5 * np.sum(poses[:, :2] ** 2, axis=1) / 0.003**2


def test_degenerate_weights_reexplore():
    lik = Flaky()
    est = make(SMCEstimator, lik, num_particles=500, mh_sweeps=2)
    est.update(DEPTH)
    lik.bad = "nan"
    with pytest.warns(DegenerateWeightsWarning, match="re-exploring"):
        d = est.update(DEPTH)
    assert d["degenerate"] == "reexplored" and d["likelihood_bad"] == 500
    b = est.belief()
    assert np.all(np.isfinite(b.weights)) and d["explored_fraction"] <= 1.0
    assert np.all(np.abs(b.poses[:, :2]) < 0.01)


def test_degenerate_everywhere_resets_to_prior_without_crashing():
    est = make(SMCEstimator, Flaky("-inf", always=True), num_particles=300)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        d = est.update(DEPTH)
    assert sum(issubclass(x.category, DegenerateWeightsWarning) for x in w) == 2
    assert d["degenerate"] == "reset_to_prior"
    b = est.belief()
    assert np.allclose(b.weights, 1 / 300) and np.all(BOUNDS.contains(b.poses))
    assert est.history[-1] is d


def test_partial_nan_gets_zero_weight():
    class HalfNaN(GaussVM):
        def log_likelihood(self, poses, obs, action=None):
            out = super().log_likelihood(poses, obs, action)
            return np.where(poses[:, 0] > 0, np.nan, out)

    est = make(PFEstimator, HalfNaN(s=0.005), num_particles=2000, resample_when="ess",
               ess_threshold=0.0)
    d = est.update(DEPTH)
    b = est.belief()
    assert d["likelihood_bad"] > 0 and d["degenerate"] is None
    assert np.all(b.weights[b.poses[:, 0] > 0] == 0)


# ----------------------------------------------------------------------------- contact phase, API
def test_contact_phase_uses_joint_likelihood_action_and_particle_count():
    depth, joint = GaussVM(s=0.003), GaussVM(mu=(0.002, 0.0), s=0.002)
    est = make(SMCEstimator, depth, joint, num_particles=1000, num_particles_contact=200,
               mh_sweeps=1, alpha_contact=0.0)
    est.update(DEPTH)
    a = ProbeAction(0.001, 0.0, 0.1)
    d = est.update(contact_obs(a))
    assert d["phase"] == "contact" and d["num_particles"] == 200 and d["mh_sweeps"] == 0
    assert d["explored_fraction"] == 0.0
    n, obs, act = joint.calls[-1]
    assert n == 200 and act == a and isinstance(obs, ContactObservation)
    assert len(est.belief()) == 200
    assert {"propose", "likelihood", "resample", "mh"} <= set(d["timings"])


def test_resample_when_ess_below_threshold_and_scheme_choice():
    lik = GaussVM(s=0.002)
    for thr, want in ((0.0, False), (1.0, True)):
        est = make(PFEstimator, lik, num_particles=1000, resample_when="ess", ess_threshold=thr,
                   resampling="residual")
        d = est.update(DEPTH)
        assert d["resampled"] is want and d["ess_pre_resample"] < 1000
        assert (d["ess"] == pytest.approx(1000)) is want
    est = make(PFEstimator, lik, num_particles=1000)  # default: always, systematic
    d = est.update(DEPTH)
    assert d["resampled"] and np.allclose(est.belief().log_w, 0.0)
    assert d["unique_particles"] < 1000  # duplicates after resampling a peaked set


def test_likelihood_scale_beta():
    """b_0, α = 1: log w = β L exactly (uniform proposal = prior); β_contact for probes."""
    lik = GaussVM(s=0.004)
    for beta in (1.0, 2.5):
        est = make(PFEstimator, lik, num_particles=500, resample_when="ess", ess_threshold=0.0,
                   beta_depth=beta, beta_contact=3.0)
        est.update(DEPTH)
        b = est.belief()
        ref = beta * lik.log_likelihood(b.poses, None)
        assert np.allclose(b.log_w - b.log_w.max(), ref - ref.max())
    assert SMCEstimator.Config().beta_depth == 32.0 and SMCEstimator.Config().beta_contact == 1.0


def test_map_after_resampling_is_the_highest_posterior_particle():
    """A resampled belief (all weights equal) from b_0 with a Gaussian-bump likelihood: the
    prior is uniform, so the MAP is the resampled particle of highest L, next to the bump;
    particle 0 (the old answer, a random draw) is not it."""
    mu, th0 = np.array([0.003, -0.002]), 1.0
    lik = GaussVM(mu=mu, s=0.001, theta0=th0, kappa=20.0)
    est = make(PFEstimator, lik, num_particles=4000, point_estimate="map", seed=4)
    d = est.update(DEPTH)
    b = est.belief()
    assert d["resampled"] and np.all(b.log_w == 0.0)
    log_L = lik.log_likelihood(b.poses, None)
    np.testing.assert_allclose(b.log_posterior, log_L + BOUNDS.log_density(b.poses))
    e = est.estimate()
    np.testing.assert_array_equal(e, b.poses[np.argmax(log_L)])
    assert np.linalg.norm(e[:2] - mu) < 6e-4 and abs(wrap_yaw(e[2] - th0)) < 0.15
    assert log_L.max() > lik.log_likelihood(b.poses[:1], None)[0] + 1.0  # not particle 0
    # MH moves the particles and their log posterior with them
    smc = make(SMCEstimator, lik, num_particles=2000, mh_sweeps=3, point_estimate="map")
    smc.update(DEPTH)
    bs = smc.belief()
    np.testing.assert_allclose(bs.log_posterior, lik.log_likelihood(bs.poses, None)
                               + BOUNDS.log_density(bs.poses))
    np.testing.assert_array_equal(smc.estimate(), bs.poses[np.argmax(bs.log_posterior)])


def test_point_estimate_map_and_mean():
    prev = ParticleBelief(np.array([[0.0, 0.0, 0.1], [0.004, 0.0, 0.3]]), np.log([0.6, 0.4]))
    for pe, want in (("map", [0.0, 0.0, 0.1]), ("mean", [0.0016, 0.0, None])):
        est = make(SMCEstimator, GaussVM(), point_estimate=pe)
        est.set_belief(prev)
        e = est.estimate()
        assert np.allclose(e[:2], want[:2])
        if want[2] is not None:
            assert e[2] == pytest.approx(want[2])


def test_config_and_errors():
    cfg = build("estimator", {"kind": "smc", "num_particles": 123}, None).cfg
    assert cfg.num_particles == 123 and cfg.resampling == "systematic" and cfg.mh_sweeps == 10
    assert cfg.sampler == "tempered" and cfg.vision_offset  # the defaults; sir: the paper's
    with pytest.raises(Exception, match="unknown resampling scheme"):
        SMCEstimator.Config(resampling="nope")
    with pytest.raises(Exception, match="mh_sweeps"):
        PFEstimator.Config(mh_sweeps=3)  # pf has no MH moves
    with pytest.raises(Exception, match="kernel_sigma"):
        SMCEstimator.Config(kernel_sigma=[0.001, 0.0, 0.1])
    est = SMCEstimator(SMCEstimator.Config(sampler="sir"), None, depth_likelihood=GaussVM())
    with pytest.raises(BctoolkitError, match="reset"):
        est.update(DEPTH)
    with pytest.raises(ConfigError, match="rng"):
        est.reset(BOUNDS, 0)
    est.reset(BOUNDS, np.random.default_rng(0))
    with pytest.raises(ObservationError, match="DepthObservation or ContactObservation"):
        est.update(np.zeros(3))

    class Wrong:
        def log_likelihood(self, poses, obs, action=None):
            return np.zeros(3)

    est._depth = Wrong()
    with pytest.raises(ObservationError, match="depth_likelihood.log_likelihood"):
        est.update(DEPTH)


_SYNTH = None


def test_builds_likelihood_plugins_from_its_config():
    global _SYNTH
    if _SYNTH is None:
        @register("likelihood", "_test_smc_gauss")
        class Synth(GaussVM):
            from bctoolkit.core.config import PluginConfig as Config  # noqa: N814

            def __init__(self, cfg, task):
                super().__init__(mu=(0.001, 0.001), s=0.002)
                self.task = task

        _SYNTH = Synth
    task = object()
    est = build("estimator", {"kind": "pf", "num_particles": 800,
                              "depth_likelihood": {"kind": "_test_smc_gauss"},
                              "joint_likelihood": "_test_smc_gauss"}, task)
    est.reset(BOUNDS, np.random.default_rng(0))
    est.update(DEPTH)
    est.update(contact_obs())
    assert isinstance(est.depth_likelihood, _SYNTH) and est.depth_likelihood.task is task
    assert est.joint_likelihood is not est.depth_likelihood
    assert np.allclose(est.estimate()[:2], 0.001, atol=5e-4)


class _GaussX:
    """Contact likelihood informative in x only: log L = -(x - mu)² / (2 s²)."""

    def __init__(self, mu=0.0, s=0.002):
        self.mu, self.s, self.calls = mu, s, 0

    def log_likelihood(self, poses, obs, action=None):
        self.calls += 1
        return -0.5 * (poses[:, 0] - self.mu) ** 2 / self.s**2


@pytest.mark.parametrize("target", ["full", "recursive"])
def test_contact_target_static_pose_variance(target):
    """Vision: Gaussian s in xy (v = s²); then k probes informative in x only (s_c). The full
    target is b̂_γ Π L_i: var y stays s² + σ_K² (smoothed once), var x = 1/(1/(s²+σ_K²) + k/s_c²).
    The recursion of eq. 19 re-smooths at every probe: var y grows by σ_K² per probe."""
    s, sk, sc = 0.002, 0.001, 0.002
    wide = PoseBounds(np.array([-0.02, -0.02, -np.pi]), np.array([0.02, 0.02, np.pi]))
    joint = _GaussX(s=sc)
    est = PFEstimator(PFEstimator.Config(num_particles=6000, alpha=0.0, alpha_contact=0.0,
                                         beta_depth=1.0, kernel_sigma=[sk, sk, 0.1],
                                         kernel_sigma_contact=[sk, sk, 0.1],
                                         contact_target=target),
                      None, depth_likelihood=GaussVM(s=s, kappa=0.0), joint_likelihood=joint)
    est.reset(wide, np.random.default_rng(3))
    est.update(DEPTH)
    vx = vy = s**2
    for k in range(1, 4):
        est.update(contact_obs())
        if target == "full":
            vy_k = s**2 + sk**2
            vx_k = 1.0 / (1.0 / (s**2 + sk**2) + k / sc**2)
        else:
            vy = vy + sk**2
            vx = 1.0 / (1.0 / (vx + sk**2) + 1.0 / sc**2)
            vx_k, vy_k = vx, vy
        cov = est.belief().covariance()
        assert cov[0, 0] == pytest.approx(vx_k, rel=0.12), (k, cov[0, 0], vx_k)
        assert cov[1, 1] == pytest.approx(vy_k, rel=0.12), (k, cov[1, 1], vy_k)
    # full: probe k re-evaluates all k probes on the new draws (1 + 2 + 3 calls)
    assert joint.calls == (6 if target == "full" else 3)


def test_mode_mean_picks_the_heavier_yaw_mode():
    """Two yaw modes 180° apart (60% / 40%) at different xy: the weighted mean lands between them
    in xy), mode_mean is the mean of the heavier mode; a single narrow mode gives ≈ the mean."""
    from bctoolkit.estimators.smc import mode_mean_pose

    rng = np.random.default_rng(4)
    a = np.c_[rng.normal(0.001, 3e-4, (600, 2)), rng.normal(0.1, 0.01, 600)]
    b = np.c_[rng.normal(0.0, 3e-4, (400, 2)), wrap_yaw(rng.normal(0.1 + np.pi, 0.01, 400))]
    P = np.r_[b, a]  # the minority first: the result must not depend on the order
    W = np.full(1000, 1e-3)
    m = mode_mean_pose(P, W, [1e-3, 1e-3, 0.05], [2e-3, 2e-3, 0.2])
    assert np.allclose(m[:2], a[:, :2].mean(0), atol=1e-9) and abs(m[2] - a[:, 2].mean()) < 1e-6
    est = make(SMCEstimator)
    est.set_belief(ParticleBelief(P, np.log(W)))
    assert np.allclose(est.estimate(), m)
    # the plain mean is dragged between the modes
    assert abs(ParticleBelief(P, np.log(W)).mean()[0] - 0.001) > 3e-4
    m1 = mode_mean_pose(a, np.full(600, 1 / 600), [1e-3, 1e-3, 0.05], [2e-3, 2e-3, 0.2])
    assert np.allclose(m1, ParticleBelief(a, np.zeros(600)).mean(), atol=1e-6)


def test_heaviest_mode_estimate_follows_mass_not_the_density_peak():
    """A broad yaw mode with 60 % of the mass and a sharp one 180° away with 40 %: mode_mean
    follows the sharp mode's density peak, heaviest_mode the broad mode's mass; with one mode
    the two agree."""
    rng = np.random.default_rng(7)
    heavy = np.c_[rng.normal(0.002, 1.5e-3, (600, 2)), rng.normal(0.1, 0.15, 600)]
    sharp = np.c_[rng.normal(0.0, 1e-4, (400, 2)), wrap_yaw(rng.normal(0.1 + np.pi, 0.005, 400))]
    P, W = np.r_[sharp, heavy], np.full(1000, 1e-3)
    est = {pe: make(SMCEstimator, point_estimate=pe) for pe in ("mode_mean", "heaviest_mode")}
    for e in est.values():
        e.set_belief(ParticleBelief(P, np.log(W)))
    assert abs(wrap_yaw(est["mode_mean"].estimate()[2] - (0.1 + np.pi))) < 0.05  # the peak
    h = est["heaviest_mode"].estimate()
    assert abs(wrap_yaw(h[2] - 0.1)) < 0.1 and abs(h[0] - 0.002) < 1e-3  # the mass
    # on a C2 part the two modes are one hypothesis: both estimates are then the same pose
    from bctoolkit.estimators.smc import heaviest_mode_particles

    Pk, Wk = heaviest_mode_particles(P, W / W.sum(), 2)
    assert len(Pk) == 1000 and Wk.sum() == pytest.approx(1.0)
    for e in est.values():
        e.set_belief(ParticleBelief(heavy, np.zeros(600)))
    assert np.allclose(est["heaviest_mode"].estimate(), est["mode_mean"].estimate(), atol=1e-12)


def test_proposal_log_density_without_belief_is_the_uniform():
    # b_0 case: sample() draws from U whatever α is; log_density must agree
    prop = ExploreExploitProposal(BOUNDS, [2e-3, 2e-3, 0.4], alpha=0.3)
    d = prop.sample(50, np.random.default_rng(0))
    lp, lm = prop.log_density(d.poses)
    assert np.allclose(lp, d.log_pi) and np.allclose(lp, BOUNDS.log_density(d.poses))
    assert np.all(np.isneginf(lm))
