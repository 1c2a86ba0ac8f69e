"""GTSAM factor-graph baseline: contact-factor Jacobian vs numerical differentiation, synthetic
recovery, vision + contact fusion, under-constrained graphs reported (not crashed)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import make_baseline_task, surface_contact_evidence

from bctoolkit.core.pose import yaw_distance


@pytest.fixture(scope="module")
def task():
    return make_baseline_task()


def _fg(task, **kw):
    from bctoolkit.estimators.factor_graph import FactorGraphEstimator

    est = FactorGraphEstimator(FactorGraphEstimator.Config(**kw), task)
    est.reset(task.bounds, np.random.default_rng(0))
    return est


def test_contact_factor_jacobian_matches_numerical_derivative(task):
    import gtsam

    from bctoolkit.estimators.factor_graph import contact_factor

    rng = np.random.default_rng(1)
    true = np.array([0.552, 0.003, 0.6])
    ev = surface_contact_evidence(task, true, 6, rng)
    key = gtsam.symbol("x", 0)
    noise = gtsam.noiseModel.Isotropic.Sigma(1, 0.001)
    X0 = gtsam.Pose2(0.5525, 0.0026, 0.61)  # near the truth, off the surface: non-zero residuals
    checked = 0
    for p in ev.points_W:
        f = contact_factor(key, task.geometry, p, task.hole_z, noise)
        v = gtsam.Values()
        v.insert(key, X0)
        lin = f.linearize(v)
        A, b = lin.jacobian()  # whitened: A = H / σ, b = -e / σ
        H = A * 0.001
        e0 = -b[0] * 0.001
        num = np.zeros(3)
        eps = 1e-7
        for i in range(3):
            dxi = np.zeros(3)
            dxi[i] = eps
            vp, vm = gtsam.Values(), gtsam.Values()
            vp.insert(key, X0.retract(dxi))
            vm.insert(key, X0.retract(-dxi))
            num[i] = (f.unwhitenedError(vp)[0] - f.unwhitenedError(vm)[0]) / (2 * eps)
        assert f.unwhitenedError(v)[0] == pytest.approx(e0, abs=1e-12)
        np.testing.assert_allclose(H.reshape(3), num, rtol=1e-4, atol=1e-6)
        checked += int(np.abs(num).max() > 0.1)
    assert checked >= 3  # most points have a non-trivial gradient


def test_contact_factors_recover_synthetic_pose(task):
    rng = np.random.default_rng(2)
    true = np.array([0.548, -0.006, -1.2])
    est = _fg(task, max_contact_points=32)
    est._x = true + np.array([0.002, -0.0015, 0.03])  # initial value near the truth
    d = est.update(surface_contact_evidence(task, true, 25, rng))
    assert d["measurement"] == "contact" and d["n_points"] == 25 and not d["under_constrained"]
    e = est.estimate()
    assert np.linalg.norm(e[:2] - true[:2]) < 1e-4 and yaw_distance(e[2], true[2]) < 1e-3
    assert d["marginals"] is True
    sd = np.sqrt(np.diag(est.belief().cov))
    assert np.all(sd < [1e-3, 1e-3, 0.05])


@pytest.mark.parametrize("solver", ["lm", "isam2"])
def test_vision_then_contact_fusion(task, solver):
    from bctoolkit.estimators.registration import raycast_depth

    rng = np.random.default_rng(3)
    true = np.array([0.556, -0.004, 0.7])
    est = _fg(task, solver=solver, max_contact_points=32)
    d = est.update(raycast_depth(task, true))
    assert d["registered"] and d["solver"] == solver
    e = est.estimate()
    assert np.linalg.norm(e[:2] - true[:2]) < 1e-3
    assert yaw_distance(e[2], true[2]) < math.radians(1.0)
    P_vision = est.belief().cov
    d2 = est.update(surface_contact_evidence(task, true, 10, rng))
    assert d2["factors"] == 12  # bounds prior + 1 vision + 10 contacts
    assert np.linalg.det(est.belief().cov) < np.linalg.det(P_vision)
    e2 = est.estimate()
    assert np.linalg.norm(e2[:2] - true[:2]) < 1e-3


def test_under_constrained_graph_is_reported_not_crashed(task):
    rng = np.random.default_rng(4)
    true = np.array([0.55, 0.0, 0.2])
    for solver in ("lm", "isam2"):
        est = _fg(task, bounds_prior=False, solver=solver)
        est._x = true.copy()
        d = est.update(surface_contact_evidence(task, true, 1, rng))  # one point: rank 1
        assert d["under_constrained"] is True and d["rank"] < 3
        b = est.belief()
        assert np.all(np.isfinite(b.cov)) and np.linalg.eigvalsh(b.cov).min() > 0
        # unconstrained directions fall back to the prior variance scale
        assert np.trace(b.cov) > 1e-4


def test_no_contact_probe_adds_no_factor(task):
    from bctoolkit.core.observations import ContactEvidence

    est = _fg(task)
    n = est.graph.size()
    d = est.update(ContactEvidence(np.zeros((0, 3)), np.zeros(0), False, 0.0, np.eye(4)[None]))
    assert d["updated"] is False and est.graph.size() == n


@pytest.mark.parametrize("kind", ["gtsam", "manifold_ukf"])
def test_raw_probes_through_shared_surface_contact_evidence(task, kind):
    """Vision frame, then raw guarded-probe observations (quasi-static model at the true pose,
    F/T series through ``extract_evidence``): the same stream the SMC gets. The belief stays
    finite and positive definite, never grows, and the estimate stays near the truth."""
    from bctoolkit.core.actions import ProbeAction
    from bctoolkit.core.config import build
    from bctoolkit.estimators.registration import raycast_depth
    from bctoolkit.likelihoods.contact_evidence import extract_evidence, synthetic_observation

    rng = np.random.default_rng(5)
    true = np.array([0.556, -0.004, 0.7])
    cm = build("contact_model", {"kind": "quasistatic"}, task)
    est = build("estimator", {"kind": kind}, task)
    est.reset(task.bounds, np.random.default_rng(0))
    est.update(raycast_depth(task, true))
    logdet = np.linalg.slogdet(est.belief().cov)[1]
    for a in [ProbeAction(0.006, 0.0), ProbeAction(-0.004, -0.003, 0.5), ProbeAction(0.03, 0.03)]:
        obs = synthetic_observation(task, cm.simulate(true[None], a), 0, a, rng=rng, f_noise=0.05,
                                    t_noise=0.002)
        d = est.update(obs, a)
        assert d["measurement"] == "contact"
        assert d["in_contact"] == extract_evidence(obs, task).in_contact
        P = est.belief().cov
        assert np.all(np.isfinite(P)) and np.linalg.eigvalsh(P).min() > 0
        new = np.linalg.slogdet(P)[1]
        assert new <= logdet + 1e-3  # process noise may add a hair
        logdet = new
    e = est.estimate()
    assert np.linalg.norm(e[:2] - true[:2]) < 3e-3
    assert yaw_distance(e[2], true[2]) < math.radians(3.0)


def test_robust_vision_factors_bound_an_outlier_registration(task):
    """Three consistent registrations and one 20 mm / 0.5 rad outlier: with the Huber vision
    noise the outlier's pull is under a fifth of the Gaussian one (the plain mean of the four
    would be 5 mm / 0.125 rad away)."""
    good = np.array([0.552, -0.002, 0.3])
    est = _fg(task, bounds_prior=False)
    for dx in (-2e-4, 0.0, 2e-4):
        est.add_vision_factor(good + np.array([dx, 0.0, 0.0]))
    est.add_vision_factor(good + np.array([0.02, 0.0, 0.5]))
    d = est.solve()
    assert not d["under_constrained"]
    e = est.estimate()
    assert np.linalg.norm(e[:2] - good[:2]) < 0.2 * 0.005
    assert yaw_distance(e[2], good[2]) < 0.2 * 0.125


def test_marginal_covariance_is_rotated_to_world_axes(task):
    """A single registration factor with body-frame σ = (1 mm, 3 mm, 0.02 rad) at yaw π/2: in
    world axes the x variance is (3 mm)² and the y variance (1 mm)²."""
    est = _fg(task, bounds_prior=False, sigma_vision=[0.001, 0.003, 0.02], huber_vision=100.0)
    est.add_vision_factor(np.array([0.55, 0.0, math.pi / 2]))
    est.solve()
    np.testing.assert_allclose(np.diag(est.belief().cov), [0.003**2, 0.001**2, 0.02**2], rtol=1e-6)
