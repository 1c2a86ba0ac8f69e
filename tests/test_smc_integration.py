"""SMC + policies with the real plugins: depth likelihood (batched renderer), joint likelihood
(quasistatic contact model). Observations are synthesised from the same forward models at a
known pose (a model-consistency check, not a world evaluation)."""

import numpy as np
import pytest

from bctoolkit.core.config import ScenarioConfig, build
from bctoolkit.core.observations import DepthObservation
from bctoolkit.core.pose import wrap_yaw
from bctoolkit.core.task import TaskModel
from bctoolkit.likelihoods.contact_evidence import synthetic_observation

X_TRUE = np.array([0.546, 0.005, -1.1])


@pytest.fixture(scope="module")
def world():
    task = TaskModel.from_config(ScenarioConfig(camera={"width": 32, "height": 32}))
    depth = build("likelihood", {"kind": "depth"}, task)
    X_WC = task.observe_X_WC()
    depth.renderer.set_camera(task.intrinsics, X_WC)
    img = depth.renderer.render(X_TRUE[None])[0]
    rng = np.random.default_rng(0)
    frames = [DepthObservation.from_raw(img + rng.normal(0, 1e-3, img.shape) * (img > 0),
                                        task.intrinsics, X_WC)
              for _ in range(2)]
    return task, depth, frames


def sym_yaw_err(task, e):
    sym = np.atleast_1d(task.geometry.symmetry)
    return float(np.min(np.abs(wrap_yaw(e[2] - X_TRUE[2] - sym))))


def test_vision_then_contact_with_real_likelihoods(world):
    task, depth, frames = world
    est = build("estimator", {"kind": "smc", "num_particles": 600, "num_particles_contact": 200,
                              "beta_depth": 32.0, "mh_sweeps": 3, "mh_jump_prob": 0.2,
                              "sampler": "sir"}, task)
    est._depth = depth  # reuse the module's renderer (one GL context)
    est.reset(task.bounds, np.random.default_rng(1))
    for o in frames:
        d = est.update(o)
        assert d["phase"] == "vision" and d["degenerate"] is None
    e = est.estimate()
    assert np.linalg.norm(e[:2] - X_TRUE[:2]) < 1.5e-3
    b = est.belief()
    near = np.linalg.norm(b.poses[:, :2] - X_TRUE[:2], axis=1) < 2e-3
    assert b.weights[near].sum() > 0.8
    pol = build("policy", {"kind": "info_gain", "top_k": 16,
                           "candidates": {"center": "mean", "dxy": [-0.002, 0.0, 0.002]}}, task)
    pol.bind(est)
    assert pol.likelihood is est.joint_likelihood
    rng = np.random.default_rng(2)
    for _ in range(2):
        b = est.belief()
        cands = pol.candidates(b)
        a = pol.select(b, cands, rng)
        assert a in cands and np.all(np.isfinite(pol.last_scores)) and len(pol.last_scores) == 9
        pred = est.joint_likelihood.model.simulate(X_TRUE[None], a)
        obs = synthetic_observation(task, pred, 0, a)
        d = est.update(obs, a)
        assert d["phase"] == "contact" and d["num_particles"] == 200 and d["degenerate"] is None
    e = est.estimate()
    assert np.linalg.norm(e[:2] - X_TRUE[:2]) < 1.5e-3


@pytest.mark.slow
def test_ig_probing_resolves_a_vision_flip(world):
    """Full-size vision phase (N = 2000, 3 frames, 10 sweeps, jumps) then IG probes: the
    estimate ends within 1 mm and 0.05 rad (modulo the pocket symmetry)."""
    task, depth, frames = world
    est = build("estimator", {"kind": "smc", "num_particles": 2000, "num_particles_contact": 500,
                              "beta_depth": 32.0, "mh_jump_prob": 0.2}, task)
    est._depth = depth
    est.reset(task.bounds, np.random.default_rng(3))
    for o in frames + frames[:1]:
        est.update(o)
    pol = build("policy", {"kind": "info_gain"}, task)
    pol.bind(est)
    rng = np.random.default_rng(4)
    for _ in range(5):
        b = est.belief()
        if pol.should_stop(b):
            break
        a = pol.select(b, pol.candidates(b), rng)
        pred = est.joint_likelihood.model.simulate(X_TRUE[None], a)
        obs = synthetic_observation(task, pred, 0, a, rng=rng, f_noise=0.2, t_noise=0.005)
        est.update(obs, a)
    e = est.estimate()
    assert np.linalg.norm(e[:2] - X_TRUE[:2]) < 1e-3 and sym_yaw_err(task, e) < 0.05
