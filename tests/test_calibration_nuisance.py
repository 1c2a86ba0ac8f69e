"""The hand-eye offset nuisance of the tempered SMC: its first-order map against the exact
apparent pose, and the posterior it gives against the analytic Gaussian answer when the
probes contradict a vision prior displaced by 6 mm."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import GridBumps  # noqa: F401  (registers the _grid_bumps plugin)

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import ScenarioConfig, build
from bctoolkit.core.observations import (
    CameraIntrinsics,
    ContactObservation,
    DepthObservation,
    StopReason,
)
from bctoolkit.core.pose import wrap_yaw
from bctoolkit.core.task import TaskModel
from bctoolkit.estimators.calibration import OffsetPrior, apparent_poses, offset_jacobian
from bctoolkit.sim.noise import rotation_from_rotvec

TASK = TaskModel.from_config(ScenarioConfig(geometry={"kind": "rectangle_teeth"}))
X_WC = TASK.observe_X_WC()
C0 = 0.5 * (TASK.bounds.lo + TASK.bounds.hi)
SIG_V = (0.5e-3, 0.5e-3, 0.02)  # the vision bump (m, m, rad)
SIG_C = (0.6e-3, 0.6e-3, 0.04)  # each probe's bump


def _planar(X) -> np.ndarray:
    return np.array([X[0, 3], X[1, 3], np.arctan2(X[1, 0], X[0, 0])])


def test_offset_jacobian_matches_the_exact_apparent_pose():
    """The apparent pose of a hole seen through X_WC ∘ δ, interpreted with X_WC, moves by
    J (r, t) to first order (second-order residual at |δ| ~ 2e-3)."""
    rng = np.random.default_rng(0)
    X_WO = np.eye(4)
    X_WO[:3, :3] = rotation_from_rotvec([0.0, 0.0, 0.7])
    X_WO[:3, 3] = [C0[0] + 0.004, C0[1] - 0.003, TASK.hole_z]
    J = offset_jacobian(X_WC, X_WO[:3, 3])
    for _ in range(5):
        r, t = rng.normal(0, 2e-3, 3), rng.normal(0, 2e-3, 3)
        delta = np.eye(4)
        delta[:3, :3], delta[:3, 3] = rotation_from_rotvec(r), t
        E = X_WC @ np.linalg.inv(X_WC @ delta)  # nominal X_WC ∘ true X_CW
        d = _planar(E @ X_WO) - _planar(X_WO)
        lin = J @ np.concatenate([r, t])
        assert np.allclose(d, lin, atol=2e-5), (d, lin)
        assert np.linalg.norm(lin[:2]) > 5e-4  # the map is not trivially small


def test_offset_prior_density_and_samples_agree():
    off = OffsetPrior.from_hand_eye(X_WC, [C0[0], C0[1], TASK.hole_z], 0.005, 0.0015)
    x = off.sample(200_000, np.random.default_rng(1))
    assert np.allclose(np.cov(x.T), off.cov, rtol=0.03, atol=0.02 * np.max(np.diag(off.cov)))
    # the density integrates the Gaussian normaliser: log N(0) = -1.5 log 2π - ½ log |Σ|
    assert off.log_density(np.zeros(3))[0] == pytest.approx(
        -1.5 * np.log(2 * np.pi) - 0.5 * np.log(np.linalg.det(off.cov)))
    P = np.array([[0.5, 0.0, 3.0, 0.01, 0.0, 0.5]])
    assert apparent_poses(P)[0] == pytest.approx([0.51, 0.0, wrap_yaw(3.5)])


def _run(vision_offset: bool, seed: int, x_v, x_c, probes=2, n=1500, sweeps=5):
    frame = DepthObservation(np.ones((4, 4)), CameraIntrinsics.from_fov(4, 4, 0.6), X_WC)
    cfg = {"kind": "smc", "num_particles": n, "beta_depth": 1.0, "beta_contact": 1.0,
           "sampler": "tempered", "tempered_sweeps": sweeps, "tempered_sweeps_contact": sweeps,
           "tempered_sweeps_intermediate": None,  # every stage mixes fully: the target's check
           "independent_prob": 0.3, "vision_offset": vision_offset, "point_estimate": "mean",
           "hand_eye_sigma_rotation": 0.005, "hand_eye_sigma_translation": 0.0015,
           "depth_likelihood": {"kind": "_grid_bumps", "modes": [list(x_v)],
                                "amplitudes": [1.0], "sigma": list(SIG_V)},
           "joint_likelihood": {"kind": "_grid_bumps", "modes": [list(x_c)],
                                "amplitudes": [1.0], "sigma": list(SIG_C)}}
    est = build("estimator", cfg, TASK)
    est.reset(TASK.bounds, np.random.default_rng(seed))
    est.update(frame)
    a = ProbeAction(0.0, 0.0, 0.0)
    probe = ContactObservation(np.array([0.0]), np.zeros((1, 6)), np.eye(4)[None],
                               StopReason.MAX_DISPLACEMENT, a)
    for _ in range(probes):
        diag = est.update(probe)
    return est, diag


def _analytic_mean(Sig_vision, x_v, x_c, probes):
    A = np.linalg.inv(Sig_vision)
    B = probes * np.linalg.inv(np.diag(np.square(SIG_C)))
    return np.linalg.solve(A + B, A @ x_v + B @ x_c)


@pytest.mark.parametrize("seed", [0, 1])
def test_probes_move_a_vision_prior_displaced_by_6mm(seed):
    """Vision says x_v, two probes say x_c = x_v + 6 mm in x. With the nuisance the posterior
    mean is the analytic N(x_v, Σ_v + Σ_Δ)·N(x_c, Σ_c/2) mean (near x_c); without it, the
    exact answer N(x_v, Σ_v)·N(x_c, Σ_c/2) lies 2.6 mm short of x_c (the 12σ conflict is hard
    to sample, so only that side is checked), so the probes cannot win."""
    x_v = C0 + np.array([0.002, -0.001, 0.4])
    x_c = x_v + np.array([0.006, 0.0, 0.0])
    est, diag = _run(True, seed, x_v, x_c)
    Sig_d = est._offset.cov  # noqa: SLF001  (the prior the estimator built)
    m_on = _analytic_mean(np.diag(np.square(SIG_V)) + Sig_d, x_v, x_c, 2)
    m_off = _analytic_mean(np.diag(np.square(SIG_V)), x_v, x_c, 2)
    assert np.linalg.norm(m_off[:2] - x_c[:2]) > 2.5e-3
    got = est.estimate()
    assert np.allclose(got[:2], m_on[:2], atol=1.5e-4), (got, m_on)
    assert abs(got[2] - m_on[2]) < 0.01
    assert np.linalg.norm(got[:2] - x_c[:2]) < 1.5e-3  # recovered: within 1.5 mm of the probes
    assert "vision_offset_mean" in diag
    est0, _ = _run(False, seed, x_v, x_c)
    got0 = est0.estimate()
    assert np.linalg.norm(got0[:2] - x_c[:2]) > 2.5e-3


def test_offset_without_a_task_is_a_clear_config_error():
    from bctoolkit.core.errors import ConfigError

    est = build("estimator", {"kind": "smc", "num_particles": 50,
                              "depth_likelihood": {"kind": "_grid_bumps", "modes": [list(C0)],
                                                   "amplitudes": [1.0]}}, None)
    est.reset(TASK.bounds, np.random.default_rng(0))
    frame = DepthObservation(np.ones((4, 4)), CameraIntrinsics.from_fov(4, 4, 0.6), X_WC)
    with pytest.raises(ConfigError, match="vision_offset"):
        est.update(frame)
