"""IG selection's batched path (every candidate in one contact-model call, the pairwise scores
as block array operations) against the per-action path, on fixed beliefs and candidate sets."""

import numpy as np
import pytest
from conftest import make_contact_task

from bctoolkit.core.belief import ParticleBelief
from bctoolkit.core.config import build
from bctoolkit.core.interfaces import BatchedContactModel, BatchedPairwiseLikelihood
from bctoolkit.core.observations import ContactPrediction
from bctoolkit.core.pose import wrap_yaw
from bctoolkit.likelihoods.trajectory import trajectory_log_likelihood_blocks
from bctoolkit.policies.base import CandidateConfig, candidate_actions, particles_of


def _belief(task, n, seed, off=None):
    """Post-vision-like belief around the bounds centre: ±1.5 mm, two yaw modes; ``off``
    pushes the first particles far away (footprints partly off the block)."""
    rng = np.random.default_rng(seed)
    c = 0.5 * (task.bounds.lo + task.bounds.hi)
    p = c + np.column_stack([rng.normal(0, 1.5e-3, n), rng.normal(0, 1.5e-3, n),
                             rng.choice([0.0, np.pi], n) + rng.normal(0, 0.05, n)])
    if off is not None:
        p[:5, :2] += off
    p[:, 2] = wrap_yaw(p[:, 2])
    return ParticleBelief(p, np.log(rng.uniform(0.2, 1.0, n)))


CASES = [
    ({"kind": "joint"}, {}, None),
    ({"kind": "joint"}, {"dxy": [-0.006, 0.0, 0.006], "dtheta": [0.0, 0.4],
                         "top_particles": 4}, 0.03),
    ({"kind": "joint", "contact_mode": "centroid", "slip_overhang": None}, {}, None),
    ({"kind": "joint", "use_trajectory": False, "p_out": 0.0}, {"dtheta": [0.0, 0.2]}, 0.03),
]


@pytest.mark.parametrize("lik_cfg,cand_cfg,off", CASES)
def test_batched_ig_equals_the_per_action_path(lik_cfg, cand_cfg, off):
    task = make_contact_task()
    lik = build("likelihood", lik_cfg, task)
    assert isinstance(lik, BatchedPairwiseLikelihood)
    pol = build("policy", {"kind": "info_gain", "top_k": 48}, task)
    pol._lik = lik
    belief = _belief(task, 300, 11, off)
    cands = candidate_actions(belief, task, CandidateConfig(center="mean", **cand_cfg))
    poses = particles_of(belief, 48, None).poses
    P_b, P_a = pol.pairwise(poses, cands, batched=True), pol.pairwise(poses, cands, batched=False)
    assert P_b.shape == (len(cands), 48, 48)
    assert np.array_equal(P_b, P_a)  # bit for bit, -inf where the per-action path has it
    ig_b = pol.scores(belief, cands, batched=True)
    ig_a = pol.scores(belief, cands, batched=False)
    np.testing.assert_allclose(ig_b, ig_a, rtol=0, atol=1e-9)
    assert np.array_equal(ig_b, ig_a)
    assert pol.select(belief, cands, None) == cands[int(np.argmax(ig_a))]


def test_simulate_actions_rows_are_the_single_action_predictions():
    task = make_contact_task()
    model = build("contact_model", {"kind": "quasistatic"}, task)
    assert isinstance(model, BatchedContactModel)
    belief = _belief(task, 40, 3, off=0.03)  # some footprints off the block: both clip paths
    cands = candidate_actions(belief, task, CandidateConfig(center="mean", dxy=[-0.02, 0.0]))
    poses = belief.poses
    batch = model.simulate_actions(poses, cands)
    d_b, alt_b = model.entry_alternative_actions(poses, cands, batch)
    K = len(poses)
    for m, a in enumerate(cands):
        rows = np.arange(m * K, (m + 1) * K)
        one = model.simulate(poses, a)
        d, alt = model.entry_alternative(poses, a, one)
        for got, want in ((batch.take(rows), one), (alt_b.take(rows), alt)):
            for f in ("in_contact", "stop_z", "points_W", "mask", "valid", "X_WT_traj"):
                assert np.array_equal(getattr(got, f), getattr(want, f)), f
        assert np.array_equal(d_b[rows], d)


def test_trajectory_blocks_general_and_height_only_paths_agree():
    rng = np.random.default_rng(0)
    X = np.tile(np.eye(4), (2, 6, 5, 1, 1))
    X[..., 2, 3] = rng.choice([0.1, 0.12, 0.15], size=(2, 6, 5))
    X[1, :, :, 0, 3] = rng.normal(0, 1e-3, (6, 5))  # block 1: general path
    got = trajectory_log_likelihood_blocks(X, X, 1e-3, 0.02)
    t = X[..., :3, 3]
    want = -np.sum((t[:, :, None] - t[:, None]) ** 2, axis=-1).sum(-1) / (2e-6)
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_prediction_concat_pads_points():
    a = ContactPrediction(np.ones(2, bool), np.zeros(2), np.ones((2, 1, 3)), np.ones((2, 1), bool),
                          np.ones(2, bool))
    b = ContactPrediction(np.ones(1, bool), np.zeros(1), np.ones((1, 3, 3)), np.ones((1, 3), bool),
                          np.ones(1, bool))
    c = ContactPrediction.concat([a, b])
    assert c.points_W.shape == (3, 3, 3) and c.mask.sum() == 5 and c.X_WT_traj is None


class _PerActionModel:
    """The quasi-static model without its batched hooks (simulate + entry_alternative only)."""

    def __init__(self, inner):
        self.inner = inner

    def simulate(self, poses, action):
        return self.inner.simulate(poses, action)

    def entry_alternative(self, poses, action, pred):
        return self.inner.entry_alternative(poses, action, pred)


def test_batched_pairwise_falls_back_to_per_action_simulations():
    task = make_contact_task()
    lik = build("likelihood", {"kind": "joint"}, task)
    ref = lik.model
    belief = _belief(task, 100, 5)
    cands = candidate_actions(belief, task, CandidateConfig(center="mean", dxy=[-0.003, 0.003]))
    poses = particles_of(belief, 24, None).poses
    want = lik.pairwise_log_likelihoods(poses, cands)
    lik.model = _PerActionModel(ref)
    assert not isinstance(lik.model, BatchedContactModel)
    got = lik.pairwise_log_likelihoods(poses, cands)
    assert np.array_equal(got, want)
    assert np.array_equal(got[1], lik.pairwise_log_likelihood(poses, cands[1]))
