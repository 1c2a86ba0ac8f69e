"""Probing policies: MAP, Thompson, random, information gain (Alg. 1), A_dip and stopping."""

from types import SimpleNamespace

import numpy as np
import pytest

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.belief import ParticleBelief
from bctoolkit.core.config import build
from bctoolkit.core.pose import compose, relative, wrap_yaw
from bctoolkit.policies.base import CandidateConfig, StopConfig, candidate_actions, is_concentrated
from bctoolkit.policies.info_gain import InfoGainPolicy, information_gain
from bctoolkit.policies.map import MAPPolicy
from bctoolkit.policies.random import RandomPolicy
from bctoolkit.policies.thompson import ThompsonPolicy

REF = np.array([0.55, 0.01, 0.3])


def task(symmetry=(0.0,), reference=REF):
    return SimpleNamespace(reference=np.asarray(reference, float),
                           geometry=SimpleNamespace(symmetry=np.asarray(symmetry),
                                                    clearance=5e-4))


class SlotProbe:
    """Synthetic joint likelihood: the pocket is a slot (half-lengths hl along the hole's x,
    hw along y) centred at the hypothesis; a probe at tool position p falls in (o = 1) or
    touches the top (o = 0). L(o | x) = 1 - ε if the prediction matches, ε otherwise."""

    def __init__(self, task, hl=0.004, hw=0.001, eps=0.05):
        self.task, self.hl, self.hw, self.eps = task, hl, hw, eps
        self.pair_calls = 0

    def simulate(self, poses, action):
        p = action.tool_pose(self.task.reference)[:2]
        q = relative(poses, np.broadcast_to(np.r_[p, 0.0], poses.shape))  # probe point in O
        return (np.abs(q[:, 0]) < self.hl) & (np.abs(q[:, 1]) < self.hw)

    def log_lik_of(self, o, poses, action):
        with np.errstate(divide="ignore"):
            hit = self.simulate(poses, action) == o
            return np.where(hit, np.log1p(-self.eps), np.log(self.eps))

    def log_likelihood(self, poses, obs, action=None):
        return self.log_lik_of(obs, poses, action)

    def pairwise_log_likelihood(self, poses, action):
        self.pair_calls += 1
        o = self.simulate(poses, action)  # each particle simulated once
        with np.errstate(divide="ignore"):
            return np.where(o[:, None] == o[None, :], np.log1p(-self.eps), np.log(self.eps))


def brute_force_alg1(belief, candidates, lik, K):
    """Alg. 1 line by line with explicit loops."""
    idx = np.argsort(-belief.weights, kind="stable")[:K]
    x, w = belief.poses[idx], belief.weights[idx] / belief.weights[idx].sum()
    H0 = -sum(wi * np.log(wi) for wi in w if wi > 0)
    out = []
    for a in candidates:
        Hbar = 0.0
        for i in range(K):
            o_i = lik.simulate(x[i:i + 1], a)[0]
            lw = np.array([np.log(w[j]) + lik.log_lik_of(o_i, x[j:j + 1], a)[0] for j in range(K)])
            what = np.exp(lw - lw.max())
            what /= what.sum()
            Hi = -sum(v * np.log(v) for v in what if v > 0)
            Hbar += w[i] * Hi
        out.append(H0 - Hbar)
    return np.array(out)


def random_belief(rng, n=40, spread=0.003):
    poses = np.column_stack([rng.uniform(-spread, spread, n), rng.uniform(-spread, spread, n),
                             rng.uniform(-np.pi, np.pi, n)]) + np.r_[REF[:2], 0.0]
    return ParticleBelief(poses, np.log(rng.dirichlet(np.ones(n))))


def test_info_gain_equals_brute_force_alg1():
    rng = np.random.default_rng(0)
    t = task()
    b = random_belief(rng)
    lik = SlotProbe(t, eps=0.1)
    pol = InfoGainPolicy(InfoGainPolicy.Config(top_k=12), t, likelihood=lik)
    cands = candidate_actions(b, t, CandidateConfig(dxy=[-0.003, 0.0, 0.003], dtheta=[0.0, 0.5]))
    ig = pol.scores(b, cands)
    assert lik.pair_calls == len(cands)  # one batched simulation per action
    assert np.allclose(ig, brute_force_alg1(b, cands, lik, 12), atol=1e-12)
    assert np.ptp(ig) > 0.05  # the candidates differ
    a = pol.select(b, cands, rng)
    assert a == cands[int(np.argmax(ig))] and np.array_equal(pol.last_scores, ig)


def test_noise_free_information_gain_is_the_observation_entropy():
    """ε = 0: õ is a deterministic function of x, so Alg. 1's IG = H(O) = -Σ_o p(o) log p(o)."""
    rng = np.random.default_rng(1)
    t = task()
    b = random_belief(rng, n=30)
    lik = SlotProbe(t, eps=0.0)
    cands = candidate_actions(b, t, CandidateConfig(dxy=[-0.002, 0.0, 0.002]))
    ig = InfoGainPolicy(InfoGainPolicy.Config(top_k=30), t, likelihood=lik).scores(b, cands)
    for a, g in zip(cands, ig, strict=True):
        o = lik.simulate(b.poses, a)
        p = np.array([b.weights[o].sum(), b.weights[~o].sum()])
        p = p[p > 0]
        assert g == pytest.approx(-np.sum(p * np.log(p)), abs=1e-12)


def test_information_gain_identities():
    w = np.log([0.5, 0.25, 0.25])
    uninformative = np.zeros((1, 3, 3))
    assert information_gain(w, uninformative)[0] == pytest.approx(0.0, abs=1e-15)
    perfect = np.where(np.eye(3, dtype=bool), 0.0, -np.inf)[None]
    assert information_gain(w, perfect)[0] == pytest.approx(1.5 * np.log(2))
    # rows that are entirely -inf or NaN (failed simulations) carry no information
    broken = np.full((1, 3, 3), np.nan)
    assert information_gain(w, broken)[0] == pytest.approx(0.0, abs=1e-15)


def bimodal_belief(rng, n=20):
    """Same centre, yaw modes 0 (w 0.55) and π/2 (w 0.45), tiny jitter inside each mode."""
    c = REF.copy()
    c[2] = 0.0
    j = rng.normal(0, 1e-5, (2 * n, 3))
    poses = np.concatenate([np.tile(c, (n, 1)), np.tile(c + [0, 0, np.pi / 2], (n, 1))]) + j
    return ParticleBelief(poses, np.log(np.r_[np.full(n, 0.55 / n), np.full(n, 0.45 / n)]))


def test_info_gain_separates_bimodal_belief_where_map_does_not():
    rng = np.random.default_rng(2)
    t = task()
    b = bimodal_belief(rng)
    lik = SlotProbe(t, hl=0.004, hw=0.001, eps=0.02)
    cands = candidate_actions(b, t, CandidateConfig(center="map", dxy=[-0.003, 0.0, 0.003]))
    modes = np.array([b.poses[0], b.poses[-1]])

    def separates(a):
        o = lik.simulate(modes, a)
        return o[0] != o[1]

    a_map = MAPPolicy(MAPPolicy.Config(), t).select(b, cands, rng)
    assert not separates(a_map)  # the slot centre is inside the pocket under both modes
    pol = InfoGainPolicy(InfoGainPolicy.Config(top_k=40), t, likelihood=lik)
    a_ig = pol.select(b, cands, rng)
    assert separates(a_ig)
    ig_map = pol.scores(b, [a_map])[0]
    assert pol.last_scores.max() > ig_map + 0.4


def test_map_and_thompson_probe_hypotheses():
    rng = np.random.default_rng(3)
    t = task()
    b = random_belief(rng, n=5)
    cands = candidate_actions(b, t)
    a = MAPPolicy(MAPPolicy.Config(), t).select(b, cands, rng)
    X = compose(REF, a.as_array())
    assert np.allclose(X[:2], b.map()[:2]) and abs(wrap_yaw(X[2] - b.map()[2])) < 1e-12
    snap = MAPPolicy(MAPPolicy.Config(snap_to_candidates=True), t).select(b, cands, rng)
    assert snap in cands
    th = ThompsonPolicy(ThompsonPolicy.Config(), t)
    hits = np.zeros(5)
    for _ in range(4000):
        x = compose(REF, th.select(b, cands, rng).as_array())
        hits[np.argmin(np.linalg.norm(b.poses[:, :2] - x[:2], axis=1))] += 1
    assert np.allclose(hits / 4000, b.weights, atol=0.03)
    r = RandomPolicy(RandomPolicy.Config(), t)
    picks = [cands.index(r.select(b, cands, rng)) for _ in range(2500)]
    assert np.allclose(np.bincount(picks, minlength=len(cands)) / 2500, 1 / len(cands), atol=0.03)
    r1 = [r.select(b, cands, np.random.default_rng(9)) for _ in range(3)]
    assert r1[0] == r1[1] == r1[2]  # deterministic given the generator


def test_candidate_set_grid_around_the_belief():
    rng = np.random.default_rng(4)
    t = task()
    b = random_belief(rng, n=10)
    cands = candidate_actions(b, t)
    assert len(cands) == 25 and all(isinstance(a, ProbeAction) for a in cands)
    targets = np.array([compose(REF, a.as_array()) for a in cands])
    c = b.map()
    off = relative(np.broadcast_to(c, targets.shape), targets)
    assert np.allclose(np.sort(np.unique(np.round(off[:, 0], 9))),
                       [-0.004, -0.002, 0, 0.002, 0.004])
    assert np.allclose(off[:, 2], 0.0, atol=1e-12)
    more = candidate_actions(b, t, CandidateConfig(dxy=[0.0], dtheta=[0.0, 0.3], top_particles=3))
    assert len(more) == 5
    top = np.array([compose(REF, a.as_array()) for a in more[2:]])
    assert np.allclose(top, b.top_k(3).poses)


def test_concentration_stop_is_symmetry_aware():
    rng = np.random.default_rng(5)
    n = 200
    tight = np.column_stack([rng.normal(0.55, 1e-4, n), rng.normal(0, 1e-4, n),
                             rng.normal(0, 0.005, n)])
    b = ParticleBelief.uniform(tight)
    assert is_concentrated(b, task())[0]
    flipped = tight.copy()
    flipped[::2, 2] += np.pi  # two modes related by a half turn
    bf = ParticleBelief.uniform(flipped)
    assert not is_concentrated(bf, task())[0]
    stop, info = is_concentrated(bf, task(symmetry=(0.0, np.pi)))
    assert stop and info["symmetry_order"] == 2
    wide = tight.copy()
    wide[:, 0] += rng.normal(0, 0.003, n)
    assert not is_concentrated(ParticleBelief.uniform(wide), task())[0]
    assert not is_concentrated(b, task(), StopConfig(enabled=False))[0]
    tight_fit = task()
    tight_fit.geometry.clearance = 1e-4  # the default threshold is the geometry's clearance
    stop, info = is_concentrated(b, tight_fit)
    assert not stop and info["position_threshold"] == 1e-4 and info["position_spread"] > 1e-4
    pol = build("policy", {"kind": "map", "stop": {"position_spread": 1e-6}}, task())
    assert not pol.should_stop(b) and len(pol.candidates(b)) == 25


def test_info_gain_binds_to_the_estimator_likelihood():
    t = task()
    lik = SlotProbe(t)
    est = SimpleNamespace(joint_likelihood=lik)
    pol = build("policy", {"kind": "info_gain", "top_k": 4}, t)
    pol.bind(est)
    assert pol.likelihood is lik
    b = bimodal_belief(np.random.default_rng(6), n=2)
    a = pol.select(b, pol.candidates(b), np.random.default_rng(0))
    assert isinstance(a, ProbeAction) and lik.pair_calls == 25


def test_policies_accept_a_gaussian_belief_and_an_estimator_without_joint():
    from bctoolkit.core.belief import GaussianBelief

    t = task()
    g = GaussianBelief(np.r_[REF[:2], 0.2], np.diag([1e-6, 1e-6, 0.01]))
    lik = SlotProbe(t)
    pol = InfoGainPolicy(InfoGainPolicy.Config(top_k=8), t, likelihood=lik)
    pol.bind(SimpleNamespace())  # a baseline estimator: the policy keeps its own likelihood
    assert pol.likelihood is lik
    cands = pol.candidates(g)
    assert len(cands) == 25 and pol.select(g, cands, np.random.default_rng(0)) in cands
    a = MAPPolicy(MAPPolicy.Config(), t).select(g, cands, np.random.default_rng(0))
    assert np.allclose(compose(REF, a.as_array()), g.mean())
    thompson = ThompsonPolicy(ThompsonPolicy.Config(), t)
    assert isinstance(thompson.select(g, cands, np.random.default_rng(0)), ProbeAction)


def test_map_and_top_k_merge_resampled_duplicates():
    """After resampling all weights are equal: the MAP is the state with the most copies (not
    particle 0) and the top-K are unique states with their summed mass."""
    from bctoolkit.core.belief import ParticleBelief
    from bctoolkit.policies.base import particles_of, point_of

    a, b, c = [0.001, 0.0, 0.1], [0.002, 0.001, -0.2], [-0.001, 0.0, 0.3]
    P = np.array([a] + [b] * 6 + [c] * 3, dtype=float)  # particle 0 is a singleton
    bel = ParticleBelief(P, np.zeros(len(P)))
    assert np.allclose(point_of(bel, "map"), b)
    top = particles_of(bel, 2, None)
    assert len(top) == 2 and np.allclose(top.poses, [b, c])
    assert np.allclose(np.exp(top.log_w - np.logaddexp.reduce(top.log_w)), [6 / 9, 3 / 9])


def test_candidate_offsets_must_be_finite():
    from bctoolkit.core.errors import ConfigError

    with pytest.raises(ConfigError, match="dxy"):
        build("policy", {"kind": "map", "candidates": {"dxy": [0.0, float("nan")]}}, None)
