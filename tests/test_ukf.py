"""Manifold UKF baseline: identities (UKF == KF on a linear-Gaussian model), the yaw wrap,
contact updates, and pose recovery on a ray-cast frame."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import make_baseline_task, surface_contact_evidence

from bctoolkit.core.observations import ContactEvidence
from bctoolkit.core.pose import yaw_distance


@pytest.fixture(scope="module")
def task():
    return make_baseline_task()


def _ukf(task, **kw):
    from bctoolkit.estimators.ukf import ManifoldUKF

    est = ManifoldUKF(ManifoldUKF.Config(**kw), task)
    est.reset(task.bounds, np.random.default_rng(0))
    return est


def test_ukf_equals_linear_kf_on_linear_gaussian_model(task):
    est = _ukf(task, process_noise=[0.0, 0.0, 0.0])
    x0 = np.array([0.551, -0.002, 0.3])
    P0 = np.array([[4e-6, 1e-6, 2e-6], [1e-6, 9e-6, -1e-6], [2e-6, -1e-6, 1e-3]])
    est.set_state(x0, P0)
    H = np.array([[1.0, 0.0, 0.01], [0.3, 1.0, 0.0]])
    R = np.diag([1e-6, 2e-6])
    z = np.array([0.5535, 0.1623])
    est.update_measurement(z, lambda x: H @ x, R)
    S = H @ P0 @ H.T + R
    K = P0 @ H.T @ np.linalg.inv(S)
    x_kf = x0 + K @ (z - H @ x0)
    P_kf = P0 - K @ S @ K.T
    b = est.belief()
    np.testing.assert_allclose(b.mean(), x_kf, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.cov, P_kf, rtol=1e-9, atol=1e-16)
    # a second update in the same step uses regenerated sigma points: still the KF answer
    z2 = np.array([0.5531, 0.1619])
    est.update_measurement(z2, lambda x: H @ x, R)
    S2 = H @ P_kf @ H.T + R
    K2 = P_kf @ H.T @ np.linalg.inv(S2)
    np.testing.assert_allclose(est.belief().mean(), x_kf + K2 @ (z2 - H @ x_kf), atol=1e-12)
    np.testing.assert_allclose(est.belief().cov, P_kf - K2 @ S2 @ K2.T, rtol=1e-8, atol=1e-16)


def test_pose_measurement_across_the_yaw_wrap(task):
    est = _ukf(task, process_noise=[0.0, 0.0, 0.0])
    est.set_state([0.55, 0.0, math.pi - 0.05], np.diag([1e-6, 1e-6, 0.01]))
    z = np.array([0.55, 0.0, -math.pi + 0.05])  # 0.1 rad away across the wrap
    R = np.diag([1e-6, 1e-6, 0.01])
    est.update_measurement(z, lambda x: x, R, pose_like=True)
    th = est.estimate()[2]
    # equal variances: the posterior sits half-way, on the wrap, not near 0
    assert yaw_distance(th, math.pi) < 1e-6
    assert est.belief().cov[2, 2] == pytest.approx(0.005, rel=1e-6)
    # the wrap-aware residual: a measurement just past +π pulls the yaw toward it
    est.update_measurement(np.array([0.55, 0.0, -math.pi + 0.02]), lambda x: x, R, pose_like=True)
    # KF on the tangent: π + 0.02 · 0.005 / (0.005 + 0.01), wrapped to just above -π
    assert est.estimate()[2] == pytest.approx(-math.pi + 0.02 / 3, abs=1e-9)


def test_contact_updates_reduce_covariance_and_error(task):
    rng = np.random.default_rng(4)
    true = np.array([0.553, -0.003, 0.4])
    est = _ukf(task, max_contact_points=32)
    est.set_state(true + np.array([0.0015, -0.001, 0.02]), np.diag([2e-3**2, 2e-3**2, 0.03**2]))
    P_before = est.belief().cov
    err_before = np.linalg.norm(est.estimate()[:2] - true[:2])
    d = est.update(surface_contact_evidence(task, true, 12, rng))
    assert d["measurement"] == "contact" and d["n_points"] == 12
    P_after = est.belief().cov
    assert np.linalg.det(P_after) < 0.5 * np.linalg.det(P_before)
    assert np.all(np.diag(P_after) <= np.diag(P_before) + 1e-12)
    assert np.linalg.eigvalsh(P_after).min() > 0
    assert np.linalg.norm(est.estimate()[:2] - true[:2]) < err_before


def test_no_contact_probe_is_skipped(task):
    est = _ukf(task)
    P = est.belief().cov
    ev = ContactEvidence(np.zeros((0, 3)), np.zeros(0), False, 0.0, np.eye(4)[None])
    d = est.update(ev)
    assert d["updated"] is False
    np.testing.assert_array_equal(est.belief().cov, P)


def test_vision_pose_update_recovers_pose_from_broad_prior(task):
    from bctoolkit.estimators.registration import raycast_depth

    true = np.array([0.556, -0.004, 0.7])
    est = _ukf(task)
    assert est.belief().cov[2, 2] > 3.0  # full-yaw prior: var (2π)²/12
    d = est.update(raycast_depth(task, true))
    assert d["registered"] and d["measurement"] == "pose"
    e = est.estimate()
    assert np.linalg.norm(e[:2] - true[:2]) < 1e-3
    assert yaw_distance(e[2], true[2]) < math.radians(1.0)
    assert np.sqrt(est.belief().cov[2, 2]) < math.radians(2.5)


def test_vision_sdf_update_refines_a_nearby_prior(task):
    from bctoolkit.estimators.registration import raycast_depth

    true = np.array([0.552, 0.001, -0.3])
    est = _ukf(task, vision="sdf", sdf_points=60)
    est.set_state(true + np.array([0.001, 0.001, 0.02]), np.diag([2e-3**2, 2e-3**2, 0.03**2]))
    before = est.belief().cov
    d = est.update(raycast_depth(task, true))
    assert d["measurement"] == "sdf" and d["n_points"] == 60
    e = est.estimate()
    assert np.linalg.norm(e[:2] - true[:2]) < 1e-3
    assert yaw_distance(e[2], true[2]) < 0.02
    assert np.linalg.det(est.belief().cov) < np.linalg.det(before)


def test_bad_observation_type_is_a_typed_error(task):
    from bctoolkit.core.errors import ObservationError

    with pytest.raises(ObservationError, match="DepthObservation or ContactObservation"):
        _ukf(task).update(np.zeros(3))


def test_frames_at_yaw_pi_fuse_without_2pi_jumps(task):
    """True yaw just below π: registrations land on either side of the wrap; the fused
    estimate stays at ±π (a 2π jump would give a yaw error near 2π or a broken covariance)."""
    from bctoolkit.estimators.registration import raycast_depth

    true = np.array([0.551, 0.002, math.pi - 0.004])
    est = _ukf(task)
    for _ in range(3):
        d = est.update(raycast_depth(task, true))
        assert d["registered"]
        assert yaw_distance(est.estimate()[2], true[2]) < math.radians(1.0)
    assert np.sqrt(est.belief().cov[2, 2]) < math.radians(2.0)
    assert np.linalg.eigvalsh(est.belief().cov).min() > 0


def test_nis_gate_rejects_an_outlier_contact_and_keeps_the_state(task):
    rng = np.random.default_rng(6)
    true = np.array([0.553, -0.003, 0.4])
    good = surface_contact_evidence(task, true, 6, rng)
    bad = ContactEvidence(good.points_W + np.array([0.0, 0.0, 0.01]), good.scores, True,
                          good.stop_z, good.X_WT_traj)  # 10 mm above the surface
    for gate, expect_gated in ((0.999, True), (None, False)):
        est = _ukf(task, gate_probability=gate, process_noise=[0.0, 0.0, 0.0],
                   max_contact_points=32)
        est.set_state(true, np.diag([1e-3**2, 1e-3**2, 0.02**2]))
        x0, P0 = est.estimate(), est.belief().cov
        d = est.update(bad)
        assert d.get("gated", False) is expect_gated
        if expect_gated:
            # Q = 0: predict is the identity
            np.testing.assert_allclose(est.estimate(), x0, atol=1e-12)
            np.testing.assert_allclose(est.belief().cov, P0, rtol=1e-9, atol=1e-15)
        else:
            assert not np.allclose(est.estimate(), x0)
    est = _ukf(task, gate_probability=0.999, max_contact_points=32)
    est.set_state(true, np.diag([1e-3**2, 1e-3**2, 0.02**2]))
    assert "gated" not in est.update(good)
    # a rejected measurement still goes through the predict step: P grows by Q
    q = np.array([1e-4, 2e-4, 1e-3])
    est = _ukf(task, gate_probability=0.999, process_noise=q.tolist(), max_contact_points=32)
    P0 = np.diag([1e-3**2, 1e-3**2, 0.02**2])
    est.set_state(true, P0)
    assert est.update(bad)["gated"]
    np.testing.assert_allclose(est.estimate(), true, atol=1e-12)
    np.testing.assert_allclose(est.belief().cov, P0 + np.diag(q**2), rtol=1e-9, atol=1e-15)


def test_manifold_hooks_are_inverse_and_wrap():
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from bctoolkit.estimators.ukf import pose_mean, residual_pose, state_add

    fin = st.floats(-1.0, 1.0)
    ang = st.floats(-math.pi, math.pi)

    @settings(max_examples=200, deadline=None, derandomize=True)
    @given(fin, fin, ang, fin, fin, st.floats(-3.1, 3.1))
    def check(x, y, th, dx, dy, dth):
        a = np.array([x, y, th])
        d = np.array([dx, dy, dth])
        b = state_add(a, d)
        assert -math.pi < b[2] <= math.pi
        np.testing.assert_allclose(residual_pose(b, a), d, atol=1e-9)
        # symmetric sigma set about a: the tangent-space mean is a itself, even across ±π
        S = np.array([a, state_add(a, d), state_add(a, -d)])
        mean = pose_mean(S, np.array([-1.0, 1.0, 1.0]))
        np.testing.assert_allclose(residual_pose(mean, a), 0, atol=1e-9)

    check()


@pytest.mark.parametrize("field, bad", [("sigma_vision", [0.002, float("nan"), 0.03]),
                                        ("sigma_vision", [0.0, 0.002, 0.03]),
                                        ("process_noise", [1e-5, -1e-5, 1e-4])])
def test_std_lists_validated(field, bad):
    from bctoolkit.core.config import build
    from bctoolkit.core.errors import ConfigError

    for kind in ("manifold_ukf", "gtsam"):
        if kind == "gtsam" and field == "process_noise":
            continue
        with pytest.raises(ConfigError, match=field):
            build("estimator", {"kind": kind, field: bad}, None)


@pytest.mark.parametrize("kind", ["ransac_icp", "kiss_icp", "foundationpose"])
def test_point_estimator_sigma_validated(kind):
    from bctoolkit.core.config import build
    from bctoolkit.core.errors import ConfigError

    with pytest.raises(ConfigError, match="sigma"):
        build("estimator", {"kind": kind, "sigma": [0.002, float("inf"), 0.03]}, None)


def test_reset_makes_registration_independent_of_process_history(task):
    """The scene-point subsampling stream comes from the episode's generator on reset, so the
    same seed gives the same update whatever the estimator ran before."""
    from bctoolkit.estimators.registration import raycast_depth

    obs = raycast_depth(task, np.array([0.556, -0.004, 0.7]))
    used = _ukf(task)
    used.update(obs)  # consumes some of the registration's random stream
    used.reset(task.bounds, np.random.default_rng(11))
    used.update(obs)
    fresh = _ukf(task)
    fresh.reset(task.bounds, np.random.default_rng(11))
    fresh.update(obs)
    np.testing.assert_array_equal(used.estimate(), fresh.estimate())
    np.testing.assert_array_equal(used.belief().cov, fresh.belief().cov)
