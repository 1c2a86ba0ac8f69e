"""Trajectory likelihood (Eq. 13-14): known answers and no-contact probes."""

import numpy as np
import pytest
from conftest import make_contact_task

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import build
from bctoolkit.core.pose import compose, rotz, to_se3
from bctoolkit.likelihoods.contact_evidence import synthetic_observation
from bctoolkit.likelihoods.trajectory import trajectory_log_likelihood


def test_known_answer_translation_and_geodesic_rotation():
    K = 7
    X_obs = to_se3(np.zeros((K, 3)), 0.1)
    X_sim = X_obs.copy()
    X_sim[:, 0, 3] += 0.002
    X_sim[:, :3, :3] = rotz(0.05) @ X_sim[:, :3, :3]
    ll = trajectory_log_likelihood(X_obs[None], X_sim[None], sigma_t=0.001, sigma_R=0.02)
    expect = -K * (0.002 ** 2 / (2 * 0.001 ** 2) + 0.05 ** 2 / (2 * 0.02 ** 2))
    assert ll.shape == (1, 1)
    assert ll[0, 0] == pytest.approx(expect)
    assert trajectory_log_likelihood(X_obs[None], X_obs[None], 0.001, 0.02)[0, 0] == 0.0


def test_no_contact_probe_is_scored_by_the_trajectory():
    task = make_contact_task()
    m = build("contact_model", {"kind": "quasistatic"}, task)
    lik = build("likelihood", {"kind": "trajectory"}, task)
    a = ProbeAction(0.0, 0.0, 0.0)
    x_true = compose(task.probe_tool_pose(a), [0.0, 0.0, 0.0])[None]  # pocket under the peg
    obs = synthetic_observation(task, m.simulate(x_true, a), 0, a)
    assert not obs.in_contact
    H = np.r_[
        x_true,
        compose(x_true[0], [0.003, 0.0, 0.0])[None],
        compose(x_true[0], [0.0, 0.0, np.pi])[None],
    ]
    ll = lik.log_likelihood(H, obs)
    assert ll[0] == pytest.approx(0.0, abs=1e-9)
    assert ll[1] < -50 and ll[2] < -50  # both predict a stop on the top face, 10 mm higher


def test_uses_camera_poses_when_observed():
    task = make_contact_task()
    m = build("contact_model", {"kind": "quasistatic"}, task)
    a = ProbeAction(0.002, 0.0, 0.0)
    x = compose(task.probe_tool_pose(a), [-0.003, 0.0, 0.0])[None]
    obs = synthetic_observation(task, m.simulate(x, a), 0, a)
    cam = build("likelihood", {"kind": "trajectory", "use_camera": True}, task)
    tool = build("likelihood", {"kind": "trajectory", "use_camera": False}, task)
    H = compose(x[0], np.array([[0, 0, 0], [0.001, 0, 0.1], [0, 0.002, -0.2]]))
    l_cam, l_tool = cam.log_likelihood(H, obs), tool.log_likelihood(H, obs)
    assert l_cam[0] == pytest.approx(0.0, abs=1e-9) and l_tool[0] == pytest.approx(0.0, abs=1e-9)
    assert np.all(np.isfinite(l_cam)) and np.all(np.isfinite(l_tool))
