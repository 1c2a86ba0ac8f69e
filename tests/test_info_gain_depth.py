"""Alg. 1 line 6 (``policy.ig_depth``): the end-of-probe depth image in IG's predicted weights.
Known answers on a small camera task: the pairwise depth term against the brute-force Eq. 6
sums, exactly zero where the hypotheses render alike, and the choice it should make."""

import numpy as np
import pytest
from conftest import make_camera_task

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.belief import ParticleBelief
from bctoolkit.core.config import build
from bctoolkit.core.errors import ConfigError
from bctoolkit.likelihoods.depth import depth_log_likelihood
from bctoolkit.policies.info_gain import (
    pairwise_depth_log_likelihoods,
    probe_end_camera,
    simulate_depth_evidence,
)

B, P_OUT, C_OUT = 0.003, 0.1, 0.0


def _images(task, poses, action):
    r = build("renderer", {"kind": "profile"}, task)
    r.set_camera(task.intrinsics, probe_end_camera(task, action, task.hole_z + 0.005))
    return simulate_depth_evidence(r, poses, None)


def _poses(task, n, seed):
    rng = np.random.default_rng(seed)
    return task.reference + np.column_stack([rng.normal(0, 2e-3, n), rng.normal(0, 2e-3, n),
                                             rng.normal(0, 0.1, n)])


def test_pairwise_depth_term_is_the_brute_force_eq6_up_to_row_constants():
    task = make_camera_task(w=24, h=24)
    poses = _poses(task, 6, 0)
    o_d = _images(task, poses, ProbeAction(0.0, 0.0, 0.0))
    assert np.ptp(o_d, axis=0).max() > 1e-3  # the hypotheses do render differently
    D = pairwise_depth_log_likelihoods(o_d, B, P_OUT, C_OUT, scale=0.5)
    F = 0.5 * np.stack([depth_log_likelihood(o, o_d, B, P_OUT, C_OUT, "sum") for o in o_d])
    # the skipped pixels (alike in every image) add a constant per row i only
    np.testing.assert_allclose(D - D[:, :1], F - F[:, :1], rtol=1e-5, atol=1e-4)
    assert np.all(np.diag(D) >= D.max(axis=1) - 1e-9)  # õ_i is best explained by x_i


def test_pairwise_depth_term_is_exactly_zero_for_identical_images():
    img = np.random.default_rng(1).uniform(0.05, 0.2, (5, 7)).astype(np.float32)
    img[0, 0] = 0.0  # a pixel with no return
    same = np.repeat(img[None], 4, axis=0)
    assert np.array_equal(pairwise_depth_log_likelihoods(same, B, P_OUT, C_OUT, 1.0),
                          np.zeros((4, 4)))
    # pixels alike in every image change nothing, bit for bit
    diff = same.copy()
    diff[1, 2, 3] += 0.004
    pad = np.concatenate([diff, same], axis=2)
    a = pairwise_depth_log_likelihoods(diff, B, P_OUT, C_OUT, 1.0)
    assert np.array_equal(a, pairwise_depth_log_likelihoods(pad, B, P_OUT, C_OUT, 1.0))
    own = np.log((1 - P_OUT) / (2 * B) + P_OUT * np.exp(C_OUT))  # ℓ(o | o), the one pixel
    np.testing.assert_allclose(np.diag(a), own, rtol=1e-6)
    assert a[0, 1] == a[1, 0] < own - 1.0 and a[0, 2] == a[0, 3] == a[0, 0]


def _policy(task, lik_cfg, ig_depth=True, K=8):
    pol = build("policy", {"kind": "info_gain", "top_k": K, "ig_depth": ig_depth}, task)
    pol._lik = build("likelihood", lik_cfg, task)
    return pol


def _two_hypotheses(task, dx=0.002):
    """Two equally weighted hypotheses 2 mm apart along x."""
    x = np.stack([task.reference, task.reference + [dx, 0.0, 0.0]])
    return ParticleBelief(x, np.zeros(2))


DEPTH_ONLY = {"kind": "joint", "use_contact": False, "use_trajectory": False, "p_out": 0.0,
              "depth": {"kind": "depth", "reduce": "sum"}}


def test_ig_with_depth_prefers_the_probe_whose_end_image_separates_the_hypotheses():
    """Contact and trajectory off: without line 6 nothing is informative (IG = 0); with it the
    probe over the block (its camera sees the 2 mm shift) gains a good part of the log 2 nats
    two equal hypotheses hold, the probe 30 cm away (table only) exactly nothing."""
    task = make_camera_task(w=32, h=32)
    near, far = ProbeAction(0.0, 0.0, 0.0), ProbeAction(0.3, 0.0, 0.0)
    b = _two_hypotheses(task)
    off = _policy(task, DEPTH_ONLY, ig_depth=False)
    assert np.array_equal(off.scores(b, [near, far]), [0.0, 0.0])
    on = _policy(task, DEPTH_ONLY)
    ig = on.scores(b, [far, near])
    assert ig[0] == 0.0
    assert 0.2 < ig[1] <= np.log(2.0) + 1e-12
    assert on.select(b, [far, near], None) == near


def test_depth_term_adds_nothing_where_the_camera_sees_no_difference():
    """Default joint likelihood: for probes whose end image shows the table only, IG with
    line 6 equals IG without it bit for bit."""
    task = make_camera_task(w=32, h=32)
    b = _two_hypotheses(task)
    cands = [ProbeAction(0.3, 0.0, 0.0), ProbeAction(0.3, 0.01, 0.2)]
    ig_on = _policy(task, {"kind": "joint"}).scores(b, cands)
    ig_off = _policy(task, {"kind": "joint"}, ig_depth=False).scores(b, cands)
    assert np.array_equal(ig_on, ig_off)


def test_depth_term_follows_the_joint_likelihoods_depth_switch_and_weight():
    task = make_camera_task(w=32, h=32)
    b = _two_hypotheses(task)
    near = [ProbeAction(0.0, 0.0, 0.0)]
    for cfg in ({**DEPTH_ONLY, "use_depth": False}, {**DEPTH_ONLY, "w_depth": 0.0}):
        assert np.array_equal(_policy(task, cfg).depth_pairwise(b.poses, near), np.zeros((1, 2, 2)))
    D1 = _policy(task, DEPTH_ONLY).depth_pairwise(b.poses, near)
    D3 = _policy(task, {**DEPTH_ONLY, "w_depth": 3.0}).depth_pairwise(b.poses, near)
    np.testing.assert_allclose(D3, 3.0 * D1, rtol=1e-12)
    mean = _policy(task, {**DEPTH_ONLY, "depth": {"kind": "depth"}}).depth_pairwise(b.poses, near)
    np.testing.assert_allclose(mean, D1 / (32 * 32), rtol=1e-12)  # reduce: mean (Eq. 6)


def test_ig_depth_needs_the_joint_likelihood():
    task = make_camera_task(w=16, h=16)
    pol = _policy(task, {"kind": "contact"})
    with pytest.raises(ConfigError, match="policy.ig_depth"):
        pol.scores(_two_hypotheses(task), [ProbeAction(0.0, 0.0, 0.0)])


def _consts():
    A, c = np.log((1 - P_OUT) / (2 * B)), np.log(P_OUT) + C_OUT
    return np.array([A - c, -1.0 / B, c], np.float32)


def test_interpolated_pairwise_kernel_is_the_direct_one_per_pixel():
    from bctoolkit.sim.render.profile_kernels import (
        pairwise_score_kernel,
        pairwise_score_kernel_direct,
    )
    # one pixel pair per column: |o - r| from 0 to 0.3 m (past saturation) and missing depths
    d = np.r_[np.linspace(0.0, 0.05, 4001), np.geomspace(0.05, 0.3, 50)].astype(np.float32)
    o = np.full_like(d, 0.1)
    V = np.stack([o, o + d]).astype(np.float32)
    V[1, :3] = 0.0
    V[0, 3] = -1.0
    for p in range(V.shape[1]):
        a, b = np.zeros((2, 2)), np.zeros((2, 2))
        pairwise_score_kernel(V[:, p:p + 1].copy(), _consts(), a)
        pairwise_score_kernel_direct(V[:, p:p + 1].copy(), _consts(), b)
        assert abs(a[0, 1] - b[0, 1]) <= 1e-6, (p, d[p], a[0, 1], b[0, 1])
        assert a[0, 1] == a[1, 0]
    # rendered images of a belief: every pair's sum within 1e-6 nats per pixel
    task = make_camera_task(w=32, h=32)
    o_d = _images(task, _poses(task, 12, 3), ProbeAction(0.0, 0.0, 0.0))
    R = o_d.reshape(12, -1).astype(np.float32)
    a, b = np.zeros((12, 12)), np.zeros((12, 12))
    pairwise_score_kernel(R, _consts(), a)
    pairwise_score_kernel_direct(R, _consts(), b)
    assert np.abs(a - b).max() <= 1e-6 * R.shape[1]
    assert np.array_equal(a, a.T) and not np.array_equal(a, b)
    # infinite depths (no NaN, no index out of the table): the outlier score c
    Vi = np.array([[np.inf, np.inf, 0.1], [np.inf, 0.2, np.inf]], np.float32)
    out = np.zeros((2, 2))
    pairwise_score_kernel(Vi, _consts(), out)
    assert np.isfinite(out).all() and out[0, 1] == pytest.approx(3 * _consts()[2], abs=1e-5)
