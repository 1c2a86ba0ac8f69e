"""F/T contact localisation (Eq. 9-10): known point contacts on the peg are recovered."""

import numpy as np
import pytest
from conftest import make_contact_task

from bctoolkit.core.actions import ProbeAction, resample_descent
from bctoolkit.core.errors import ObservationError
from bctoolkit.core.observations import ContactObservation, StopReason
from bctoolkit.core.pose import rotz, to_se3
from bctoolkit.likelihoods.contact_evidence import (
    EvidenceConfig,
    contact_wrench_T,
    extract_evidence,
    score_candidates,
)


def X_TS_example():
    X = np.eye(4)
    X[:3, :3] = rotz(0.4)
    X[:3, 3] = [0.001, -0.002, 0.09]  # sensor above the peg top
    return X


def point_contact_obs(
    task,
    p_T,
    f_c_T,
    X_TS,
    *,
    rng=None,
    f_noise=0.0,
    t_noise=0.0,
    bias=(0.3, -0.2, -2.0, 0.01, 0.02, 0.0),
    n_free=8,
    n_contact=6,
):
    """A probe whose last samples carry the sensor reading of a point contact force f_c_T
    (on the peg, in T) at p_T; free-space samples read only the bias (peg weight + offset)."""
    R_TS, p_TS = X_TS[:3, :3], X_TS[:3, 3]
    f_sens_T = -np.asarray(f_c_T, float)
    tau_sens_T = -np.cross(np.asarray(p_T) - p_TS, f_c_T)  # about S's origin
    w_contact = np.concatenate([R_TS.T @ f_sens_T, R_TS.T @ tau_sens_T])
    n = n_free + n_contact
    ramp = np.r_[np.zeros(n_free), np.linspace(0.6, 1.0, n_contact)]
    w = np.asarray(bias)[None, :] + ramp[:, None] * w_contact[None, :]
    if rng is not None:
        w[:, :3] += rng.normal(0, f_noise, (n, 3))
        w[:, 3:] += rng.normal(0, t_noise, (n, 3))
    z = task.hole_z + task.approach_height - np.linspace(0, 0.006, n)
    X_WT = to_se3(np.tile(task.reference, (n, 1)), 0.0)
    X_WT[:, 2, 3] = z
    return ContactObservation(
        np.linspace(0, 0.3, n),
        w,
        X_WT,
        StopReason.FORCE_THRESHOLD,
        ProbeAction(0.0, 0.0, 0.0),
        None,
        X_TS,
    )


def random_contact(task, rng, mu=0.4):
    """A random surface point on the peg with a compressive force inside a cone of μ."""
    p, n = task.geometry.sample_peg_surface(1, rng)
    p, n = p[0], n[0]
    t = rng.normal(size=3)
    t -= (t @ n) * n
    t /= np.linalg.norm(t)
    f = -n * 8.0 + t * 8.0 * mu * rng.uniform(0, 1)
    return p, n, f


@pytest.fixture(scope="module")
def task():
    return make_contact_task()


def test_wrench_in_peg_frame_is_exact(task):
    p = np.array([0.004, -0.003, 0.0])
    f = np.array([0.5, -0.3, 6.0])
    obs = point_contact_obs(task, p, f, X_TS_example())
    f_T, tau_T, k, peak = contact_wrench_T(obs, EvidenceConfig())
    np.testing.assert_allclose(f_T, 0.8 * f, rtol=0, atol=1e-9)  # mean ramp of the contact samples
    np.testing.assert_allclose(tau_T, np.cross(p, f_T), atol=1e-10)
    assert k == obs.t.shape[0] - 1


def test_top_candidate_within_1mm_of_true_contact(task):
    rng = np.random.default_rng(3)
    X_TS = X_TS_example()
    errs = []
    for _ in range(25):
        p, n, f = random_contact(task, rng)
        obs = point_contact_obs(task, p, f, X_TS)
        ev = extract_evidence(obs, task)
        assert ev.in_contact
        p_W = obs.X_WT[-1, :3, :3] @ p + obs.X_WT[-1, :3, 3]
        errs.append(np.linalg.norm(ev.points_W[0] - p_W))
    assert max(errs) < 1e-3, errs


def test_top_candidate_without_refinement_still_within_1mm(task):
    rng = np.random.default_rng(5)
    cfg = EvidenceConfig(refine=False, n_candidates=20000)
    errs = []
    for _ in range(10):
        p, n, f = random_contact(task, rng)
        obs = point_contact_obs(task, p, f, np.eye(4))
        ev = extract_evidence(obs, task, cfg)
        p_W = obs.X_WT[-1, :3, :3] @ p + obs.X_WT[-1, :3, 3]
        errs.append(np.linalg.norm(ev.points_W[0] - p_W))
    assert np.median(errs) < 1e-3, errs


def test_tensile_and_out_of_cone_candidates_are_down_weighted():
    cfg = EvidenceConfig(mu=0.5, violation_factor=1e-3)
    p = np.array([[0.0, 0.0, 0.0]] * 3)
    n = np.array([[0, 0, -1.0], [0, 0, 1.0], [0, 0, -1.0]])
    f_in = np.array([0.0, 0.0, 5.0])  # pushes into the bottom face: compressive
    s = score_candidates(p, n, f_in, np.zeros(3), cfg)
    assert s[0] == pytest.approx(1.0)
    assert s[1] == pytest.approx(1e-3)  # same point, normal flipped: tensile
    f_slip = np.array([4.0, 0.0, 5.0])  # tangential 4 > μ·5 = 2.5: outside the cone
    s2 = score_candidates(p[:1], n[:1], f_slip, np.zeros(3), cfg)
    assert s2[0] == pytest.approx(1e-3)


def test_tensile_intersection_loses_to_compressive_one(task):
    # a vertical push on the bottom face: the line of action also exits through the top face,
    # where the same force would pull on the peg; the evidence must be on the bottom
    p = np.array([0.006, 0.004, 0.0])
    obs = point_contact_obs(task, p, np.array([0.0, 0.0, 7.0]), X_TS_example())
    ev = extract_evidence(obs, task)
    assert np.all(np.abs(ev.points_W[:, 2] - obs.X_WT[-1, 2, 3]) < 1e-3)


def test_noise_degrades_gracefully(task):
    X_TS = X_TS_example()
    med = []
    for sig_f, sig_t in ((0.0, 0.0), (0.05, 0.002), (0.3, 0.01)):
        rng = np.random.default_rng(11)
        errs = []
        for _ in range(20):
            p, n, f = random_contact(task, rng)
            obs = point_contact_obs(task, p, f, X_TS, rng=rng, f_noise=sig_f, t_noise=sig_t)
            ev = extract_evidence(obs, task)
            p_W = obs.X_WT[-1, :3, :3] @ p + obs.X_WT[-1, :3, 3]
            errs.append(np.linalg.norm(ev.points_W[0] - p_W))
        med.append(np.median(errs))
    assert med[0] < 1e-4
    assert med[0] <= med[1] <= med[2]
    assert med[1] < 2e-3  # small F/T noise: still millimetric
    assert med[2] < 0.03  # large noise: degraded, not garbage (peg is 30 mm)


def test_no_contact_probe_gives_explicit_no_contact_evidence(task):
    n = 10
    X_WT = to_se3(np.tile(task.reference, (n, 1)), 0.0)
    X_WT[:, 2, 3] = task.hole_z + task.approach_height - np.linspace(0, task.max_displacement, n)
    w = np.tile([0.1, 0.0, -2.0, 0.0, 0.0, 0.0], (n, 1))
    obs = ContactObservation(
        np.arange(n) * 0.1, w, X_WT, StopReason.MAX_DISPLACEMENT, ProbeAction(0.001, 0.0, 0.0)
    )
    ev = extract_evidence(obs, task)
    assert not ev.in_contact and ev.points_W.shape == (0, 3)
    assert ev.stop_z == pytest.approx(X_WT[-1, 2, 3])
    assert ev.X_WT_traj.shape == (16, 4, 4)
    np.testing.assert_allclose(
        ev.X_WT_traj[:, 2, 3], X_WT[0, 2, 3] - np.linspace(0, task.max_displacement, 16), atol=1e-12
    )


def test_resample_descent_clamps_at_stop():
    n = 5
    X = to_se3(np.zeros((n, 3)), 0.0)
    X[:, 2, 3] = 0.05 - np.array([0, 0.001, 0.002, 0.003, 0.004])
    R = resample_descent(X, 0.008, 5)  # grid 0, 2, 4, 6, 8 mm
    np.testing.assert_allclose(
        R[:, 2, 3], 0.05 - np.array([0, 0.002, 0.004, 0.004, 0.004]), atol=1e-12
    )


def test_bad_input_raises_typed_error(task):
    with pytest.raises(ObservationError, match="ContactObservation"):
        extract_evidence("not an observation", task)


def test_pre_contact_bias_cancels_a_drifting_sensor_bias(task):
    """The sensor's bias drifts linearly during the descent: the bias from the first samples
    puts the contact off by the drift's moment; re-estimating it just before the onset does
    not (the drift over the last few samples is small)."""
    p, f = np.array([0.009, -0.004, 0.0]), np.array([0.0, 0.0, 5.0])
    obs = point_contact_obs(task, p, f, np.eye(4), n_free=200, n_contact=4)
    drift = np.linspace(0.0, 1.0, obs.t.shape[0])[:, None] * np.array(
        [0.0, 0.0, 0.0, 0.004, -0.003, 0.0]
    )
    obs = ContactObservation(
        obs.t, obs.wrench_S + drift, obs.X_WT, obs.stop_reason, obs.action, None, obs.X_TS
    )
    p_W = obs.X_WT[-1, :3, :3] @ p + obs.X_WT[-1, :3, 3]
    err = {
        b: np.linalg.norm(extract_evidence(obs, task, EvidenceConfig(bias=b)).points_W[0] - p_W)
        for b in ("start", "pre_contact")
    }
    assert err["start"] > 5e-4  # 4e-3 N·m / 5 N = 0.8 mm of moment arm
    assert err["pre_contact"] < 1e-4, err
    # without free-space samples after the start window the start bias is kept (no failure)
    short = point_contact_obs(task, p, f, np.eye(4), n_free=6, n_contact=4)
    np.testing.assert_allclose(
        contact_wrench_T(short, EvidenceConfig(bias="pre_contact"))[0],
        contact_wrench_T(short, EvidenceConfig(bias="start"))[0],
    )
