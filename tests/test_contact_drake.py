"""Reduced Drake contact model: agrees with the quasi-static model, failures are invalid."""

import numpy as np
import pytest
from conftest import make_contact_task as make_task

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import build
from bctoolkit.core.pose import compose


@pytest.fixture(scope="module")
def task():
    return make_task()


@pytest.fixture(scope="module")
def drake_model(task):
    return build("contact_model", {"kind": "drake"}, task)


def test_drake_dips_agree_with_quasistatic(task, drake_model):
    a = ProbeAction(0.001, 0.0, 0.2)
    offsets = np.array([[0.0, 0.0, 0.0], [-0.003, 0.0, 0.0], [0.002, 0.003, 0.4]])
    H = compose(task.probe_tool_pose(a), offsets)
    pd = drake_model.simulate(H, a)
    pq = build("contact_model", {"kind": "quasistatic"}, task).simulate(H, a)
    assert pd.valid.all()
    np.testing.assert_array_equal(pd.in_contact, [False, True, True])
    np.testing.assert_array_equal(pd.in_contact, pq.in_contact)
    assert pd.stop_z[0] < task.hole_z  # aligned: into the pocket
    np.testing.assert_allclose(pd.stop_z, pq.stop_z, atol=5e-4)
    d = np.linalg.norm(pd.points_W[1:, 0] - pq.points_W[1:, 0], axis=1)
    assert np.all(d < 1e-3), d
    assert pd.X_WT_traj.shape == (3, 16, 4, 4)
    np.testing.assert_allclose(pd.X_WT_traj[:, 0, 2, 3], task.hole_z + task.approach_height,
                               atol=1e-9)


def test_failures_are_invalid_not_fatal(task, drake_model, monkeypatch):
    a = ProbeAction(0.0, 0.0, 0.0)
    H = compose(task.probe_tool_pose(a), np.array([[-0.003, 0.0, 0.0], [0.0, 0.0, 0.0]]))
    real = drake_model._dip
    calls = []

    def flaky(x):
        calls.append(1)
        if len(calls) == 1:
            raise RuntimeError("solver failure")
        return real(x)

    monkeypatch.setattr(drake_model, "_dip", flaky)
    pred = drake_model.simulate(H, a)
    np.testing.assert_array_equal(pred.valid, [False, True])
    lik = build("likelihood", {"kind": "joint", "contact_model": {"kind": "drake"}}, task)
    lik.model = drake_model
    lik.contact.model = lik.trajectory.model = drake_model
    from bctoolkit.likelihoods.contact_evidence import evidence_from_prediction

    calls.clear()
    ll = lik.log_likelihood(H, evidence_from_prediction(pred, 1, task.X_TC), a)
    assert ll[0] == -np.inf and np.isfinite(ll[1])


def test_wall_clock_timeout_marks_hypotheses_invalid(task):
    m = build("contact_model", {"kind": "drake", "timeout": 1e-4}, task)
    a = ProbeAction(0.0, 0.0, 0.0)
    pred = m.simulate(compose(task.probe_tool_pose(a), np.array([[0.0, 0.0, 0.0]])), a)
    assert not pred.valid[0]


def test_process_pool_gives_the_same_predictions(task):
    a = ProbeAction(0.0, 0.0, 0.0)
    rng = np.random.default_rng(0)
    offsets = np.c_[rng.uniform(-0.004, 0.004, (4, 2)), rng.uniform(-0.3, 0.3, 4)]
    H = compose(task.probe_tool_pose(a), offsets)
    one = build("contact_model", {"kind": "drake"}, task).simulate(H, a)
    pool = build("contact_model", {"kind": "drake", "workers": 2}, task)
    try:
        two = pool.simulate(H, a)
    finally:
        pool.close()
    np.testing.assert_array_equal(one.valid, two.valid)
    np.testing.assert_allclose(one.stop_z, two.stop_z)
    np.testing.assert_allclose(one.points_W, two.points_W)
