"""The part's apparent height offset h as a nuisance of the probes (estimator.height_offset).

A part that sits h higher in the robot's measured frame (arm accuracy, table, part and peg
tolerances) is the nominal part raised by h under a dip that starts at the same height: the
raised prediction must equal the quasi-static model's on such a task, the joint likelihood with
h must score an observation of the raised part as the raised task's own likelihood does, and the
SMC with the nuisance must recover h from probes whose landings the nominal height cannot
explain (without it every probe falls to the outlier branch).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_camera_task

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import build
from bctoolkit.core.task import TaskModel
from bctoolkit.likelihoods.contact_evidence import synthetic_observation

H = 0.0025  # m, the part raised by 2.5 mm (a 2σ-ish draw of the realistic world)
X_TRUE = np.array([0.5505, -0.002, 0.3])


def raised_task(task: TaskModel, h: float) -> TaskModel:
    """The task with its part h higher and the dip starting at the same height (z0 kept)."""
    g = build("geometry", {"kind": "rectangle_teeth",
                           "block_height": task.geometry.block_height + h})
    return TaskModel(g, task.bounds, task.intrinsics, task.X_TC, task.reference,
                     task.approach_height - h, task.max_displacement, task.force_threshold,
                     task.speed, task.observe_height)


@pytest.fixture(scope="module")
def tasks():
    task = make_camera_task()
    return task, raised_task(task, H)


def actions(rng, n=6):
    """Dips across the rim: offsets of 4-12 mm from the hole centre, yaw 0.3 ± 0.2 rad."""
    r, phi = rng.uniform(0.004, 0.012, n), rng.uniform(-np.pi, np.pi, n)
    return [ProbeAction(r[i] * np.cos(phi[i]), r[i] * np.sin(phi[i]),
                        0.3 + rng.uniform(-0.2, 0.2)) for i in range(n)]


def test_raised_prediction_is_the_raised_part(tasks):
    """ContactPrediction.raised(h) == the quasi-static model on the raised task, for top-face
    landings and dips into the pocket alike; raised(0) is the prediction itself."""
    task, up = tasks
    rng = np.random.default_rng(0)
    poses = task.bounds.sample(200, rng)
    m0 = build("contact_model", {"kind": "quasistatic"}, task)
    m1 = build("contact_model", {"kind": "quasistatic"}, up)
    z0 = task.hole_z + task.approach_height
    assert z0 == pytest.approx(up.hole_z + up.approach_height, abs=1e-15)
    for a in actions(rng, 3):
        inside = task.probe_tool_pose(a)[None] + rng.normal(0, [1e-4, 1e-4, 2e-3], (8, 3))
        poses = np.vstack([poses[:200], inside])  # the peg over the pocket: it dips in
        p0, p1 = m0.simulate(poses, a), m1.simulate(poses, a)
        assert p0.in_contact.any() and (p0.stop_z < task.hole_z - 1e-3).any()  # both outcomes
        r = p0.raised(H, z0, task.max_displacement)
        np.testing.assert_array_equal(r.in_contact, p1.in_contact)
        np.testing.assert_allclose(r.stop_z, p1.stop_z, atol=1e-12)
        np.testing.assert_allclose(r.points_W[r.mask], p1.points_W[p1.mask], atol=1e-12)
        np.testing.assert_allclose(r.X_WT_traj, p1.X_WT_traj, atol=1e-12)
        same = p0.raised(0.0, z0, task.max_displacement)
        np.testing.assert_array_equal(same.X_WT_traj, p0.X_WT_traj)
        np.testing.assert_array_equal(same.stop_z, p0.stop_z)


def test_joint_likelihood_with_height_scores_the_raised_part(tasks):
    """L(o | x, h) on the nominal task == L(o | x) on the task raised by h, for an observation
    of the raised part; h = 0 is the plain likelihood; at h = 0 the truth is an outlier."""
    task, up = tasks
    rng = np.random.default_rng(1)
    L0 = build("likelihood", {"kind": "joint", "use_depth": False}, task)
    L1 = build("likelihood", {"kind": "joint", "use_depth": False}, up)
    poses = np.vstack([X_TRUE, task.bounds.sample(64, rng)])
    for a in actions(rng, 2):
        obs = synthetic_observation(up, L1.model.simulate(X_TRUE[None], a), 0, a)
        ll_up = L1.log_likelihood(poses, obs, a)
        ll_h = L0.log_likelihood(poses, obs, a, height=np.full(len(poses), H))
        np.testing.assert_allclose(ll_h, ll_up, atol=1e-9)
        np.testing.assert_array_equal(L0.log_likelihood(poses, obs, a, height=np.zeros(len(poses))),
                                      L0.log_likelihood(poses, obs, a))
        assert ll_h[0] > L0.log_likelihood(poses[:1], obs, a)[0] + 5.0


def probe_stream(up: TaskModel, rng, n: int):
    model = build("contact_model", {"kind": "quasistatic"}, up)
    return [synthetic_observation(up, model.simulate(X_TRUE[None], a), 0, a)
            for a in actions(rng, n)]


def run_smc(task, stream, height: bool, seed: int):
    est = build("estimator", {"kind": "smc", "num_particles": 300, "height_offset": height},
                task)
    est.reset(task.bounds, np.random.default_rng(seed))
    diags = [est.update(o) for o in stream]
    return est, diags


@pytest.mark.parametrize("seed", [3, 4])
def test_smc_recovers_the_height_offset(tasks, seed):
    """Six dips on the part raised by 2.5 mm: with the nuisance the population's h ends within
    0.5 mm of it and the probes are explained (log evidence > -10 each after the first); without
    it the last probes sit on the outlier branch (log p_out + c_out ≈ -24.6)."""
    task, up = tasks
    stream = probe_stream(up, np.random.default_rng(seed), 6)
    _, on = run_smc(task, stream, True, seed)
    _, off = run_smc(task, stream, False, seed)
    assert abs(on[-1]["height_offset_mean"] - H) < 5e-4
    assert on[-1]["height_offset_std"] < 1e-3
    assert min(d["log_evidence"] for d in on[1:]) > -10.0
    assert max(d["log_evidence"] for d in off[1:]) < -20.0
    assert "height_offset_mean" not in off[-1]


def test_height_offset_needs_the_offset_particles():
    """height_offset on the tempered sampler without the (x, Δ) particles is refused, naming
    the fields."""
    from pydantic import ValidationError

    from bctoolkit.estimators.smc import SMCConfig

    with pytest.raises(ValidationError, match="height_offset.*vision_offset"):
        SMCConfig(height_offset=True, vision_offset=False)
    assert SMCConfig(height_offset=True, sampler="sir").height_offset  # sir: unused
    assert SMCConfig().height_offset is False


def test_a_likelihood_without_height_is_refused(tasks):
    """A joint likelihood plugin whose log_likelihood takes no ``height`` gets a ConfigError
    naming estimator.height_offset at the first probe, not a TypeError."""
    from bctoolkit.core.errors import ConfigError
    from bctoolkit.estimators.smc import SMCEstimator

    task, up = tasks
    L = build("likelihood", {"kind": "joint", "use_depth": False}, task)

    class NoHeight:
        def log_likelihood(self, poses, obs, action=None):
            return L.log_likelihood(poses, obs, action)

    cfg = build("estimator", {"kind": "smc", "num_particles": 50, "height_offset": True},
                task).cfg
    est = SMCEstimator(cfg, task, joint_likelihood=NoHeight())
    est.reset(task.bounds, np.random.default_rng(0))
    with pytest.raises(ConfigError, match="height_offset"):
        est.update(probe_stream(up, np.random.default_rng(1), 1)[0])
