"""ICP baselines (``planar_icp``, ``kiss_icp``; ``ransac_icp``: test_baseline_names.py) and
the shared planar registration (``bctoolkit.estimators.registration``).

Scans are ray-cast from the nominal hole mesh with open3d (``raycast_depth``), so these tests
do not depend on the batched renderer. The task is ``make_baseline_task`` (tests/conftest.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import make_baseline_task

from bctoolkit.core.actions import PoseBounds
from bctoolkit.core.config import PluginConfig
from bctoolkit.core.pose import yaw_distance
from bctoolkit.estimators.registration import (
    PlanarRegistration,
    RegistrationConfig,
    distinct_best,
    raycast_depth,
)


@pytest.fixture(scope="module")
def task():
    return make_baseline_task()


def _cfg(cls, **kw):
    return cls.Config(**kw)


# ----------------------------------------------------------------------------- registration
TRUE_POSES = [np.array([0.556, -0.004, 0.7]), np.array([0.545, 0.007, -2.9])]


@pytest.mark.parametrize("pose", TRUE_POSES)
def test_planar_multistart_recovers_pose_within_1mm_1deg(task, pose):
    obs = raycast_depth(task, pose)
    reg = PlanarRegistration(RegistrationConfig(), task)
    res = reg.register(obs, task.bounds)
    assert res.ok and res.n_points > 200
    assert np.linalg.norm(res.pose[:2] - pose[:2]) < 1e-3
    assert yaw_distance(res.pose[2], pose[2]) < math.radians(1.0)


@pytest.mark.parametrize("kind", ["ellipse_teeth", "rectangle", "ellipse", "arch"])
def test_planar_multistart_on_other_geometries_up_to_symmetry(kind):
    """Symmetric profiles (rectangle: 2-fold, ellipse: 2-fold) are recovered up to their
    symmetry group; the yaw error is the symmetry-aware one."""
    from bctoolkit.core.config import build
    g = build("geometry", {"kind": kind})
    t = make_baseline_task(g)
    pose = np.array([0.547, 0.004, 2.2])
    res = PlanarRegistration(RegistrationConfig(), t).register(raycast_depth(t, pose), t.bounds)
    assert np.linalg.norm(res.pose[:2] - pose[:2]) < 1e-3
    assert min(yaw_distance(res.pose[2], pose[2] + s) for s in g.symmetry) < math.radians(1.5)


def test_planar_icp_estimator_recovers_pose_and_ignores_contact(task):
    from bctoolkit.core.actions import ProbeAction
    from bctoolkit.core.observations import ContactObservation
    from bctoolkit.estimators.icp import PlanarICPEstimator

    pose = TRUE_POSES[0]
    est = PlanarICPEstimator(_cfg(PlanarICPEstimator), task)
    assert est.uses_contact is False
    est.reset(task.bounds, np.random.default_rng(1))
    prior = est.belief()
    assert prior.cov[0, 0] > 1e-5  # no registration yet: broad
    d = est.update(raycast_depth(task, pose))
    assert d["registered"]
    e = est.estimate()
    assert np.linalg.norm(e[:2] - pose[:2]) < 1e-3
    assert yaw_distance(e[2], pose[2]) < math.radians(1.0)
    b = est.belief()
    assert np.allclose(np.sqrt(np.diag(b.cov)), est.cfg.sigma)
    obs_c = ContactObservation(np.zeros(1), np.zeros((1, 6)), np.eye(4)[None], "max_displacement",
                               ProbeAction(0.0, 0.0))
    assert "ignored" in est.update(obs_c)
    assert np.allclose(est.estimate(), e)


def test_registration_reports_empty_scene(task):
    """A frame that sees only the table (block far away): no registration, belief stays broad."""
    from bctoolkit.estimators.icp import PlanarICPEstimator

    est = PlanarICPEstimator(_cfg(PlanarICPEstimator), task)
    est.reset(task.bounds, np.random.default_rng(0))
    d = est.update(raycast_depth(task, np.array([0.9, 0.4, 0.0])))
    assert d["registered"] is False
    assert est.belief().cov[2, 2] > 1.0


def test_kiss_icp_refines_to_known_pose(task):
    from bctoolkit.estimators.icp import KissICPEstimator

    pose = TRUE_POSES[1]
    est = KissICPEstimator(_cfg(KissICPEstimator), task)
    est.reset(task.bounds, np.random.default_rng(2))
    d = est.update(raycast_depth(task, pose))
    assert d["registered"] and d["method"] == "kiss_icp"
    e = est.estimate()
    assert np.linalg.norm(e[:2] - pose[:2]) < 1e-3
    assert yaw_distance(e[2], pose[2]) < math.radians(1.0)


def test_kiss_icp_from_center_converges_for_small_offset(task):
    """From the prior centre (no global search), KISS refinement (6-DoF point-to-point) gets
    close when the offset is small; it is looser than the planar point-to-plane ICP, so the
    bound is 2 mm (see docs/decisions.md, 'KISS-ICP: 2 mm bound from the prior centre')."""
    from bctoolkit.estimators.icp import KissICPEstimator

    pose = np.array([0.553, 0.002, 0.05])
    est = KissICPEstimator(_cfg(KissICPEstimator, initial_guess="center"), task)
    est.reset(PoseBounds.around((0.55, 0.0, 0.0), 0.01, 0.3), np.random.default_rng(3))
    est.update(raycast_depth(task, pose))
    e = est.estimate()
    start_err = np.linalg.norm(np.array([0.55, 0.0]) - pose[:2])
    assert np.linalg.norm(e[:2] - pose[:2]) < min(2e-3, 0.5 * start_err)
    assert yaw_distance(e[2], pose[2]) < math.radians(1.0)


def test_fpfh_ransac_variant_runs_and_returns_planar_pose(task):
    """FPFH+RANSAC is the textbook variant; on single views of flat-faced parts it may flip
    (see docs/decisions.md, 'Registration: planar multi-start, not FPFH+RANSAC'), so only
    check that it runs and returns a finite planar pose near the block."""
    pose = TRUE_POSES[0]
    reg = PlanarRegistration(RegistrationConfig(method="fpfh_ransac"), task)
    res = reg.register(raycast_depth(task, pose), task.bounds)
    assert res.ok and np.all(np.isfinite(res.pose))
    assert np.linalg.norm(res.pose[:2] - pose[:2]) < 0.05


def test_config_rejects_unknown_keys():
    from bctoolkit.core.config import validate
    from bctoolkit.core.errors import ConfigError
    from bctoolkit.estimators.icp import RansacICPEstimator

    with pytest.raises(ConfigError, match="unknown key"):
        validate(RansacICPEstimator.Config, {"kind": "ransac_icp", "sigmaa": [1, 1, 1]})
    assert issubclass(RansacICPEstimator.Config, PluginConfig)


def test_table_levelling_removes_a_camera_tilt_and_height_error(task):
    """The scan is taken from a camera pitched by 0.6° and 2 mm higher than the pose the
    estimator is told (X_WC nominal): levelling on the table plane recovers the tilt and the
    offset, and registration stays within 1°, fitting far better than the unlevelled cloud."""
    from bctoolkit.core.observations import DepthObservation
    pose = TRUE_POSES[0]
    X_nom = task.observe_X_WC()
    a = math.radians(0.6)
    R_err = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    X_true = X_nom.copy()
    X_true[:3, :3] = R_err @ X_nom[:3, :3]
    X_true[2, 3] -= 0.002  # the camera is really 2 mm lower: the scene looks 2 mm higher
    scan = raycast_depth(task, pose, X_true)
    obs = DepthObservation(scan.depth, scan.intrinsics, X_nom, scan.valid)  # told the nominal pose
    reg = PlanarRegistration(RegistrationConfig(), task)
    res = reg.register(obs, task.bounds)
    assert res.table["aligned"] and res.table["tilt"] == pytest.approx(a, abs=math.radians(0.02))
    assert res.table["offset"] > 0.001
    assert yaw_distance(res.pose[2], pose[2]) < math.radians(1.0)
    assert np.linalg.norm(res.pose[:2] - pose[:2]) < 3e-3
    raw = PlanarRegistration(RegistrationConfig(table_align=False), task).register(obs, task.bounds)
    assert raw.table == {"aligned": False}
    assert res.inlier_fraction > 0.9 and res.cost < 0.1 * raw.cost


def test_distinct_best_keeps_one_pose_per_mode():
    poses = np.array([[0.55, 0.0, 0.3], [0.5501, 0.0, 0.31], [0.55, 0.0, 0.3 - math.pi],
                      [0.5502, 0.0, 0.29], [0.56, 0.0, 0.3], [0.55, 0.0, math.pi - 0.01]])
    cost = np.array([1.0, 0.9, 1.1, 0.95, 3.0, 2.0])
    best = distinct_best(poses, cost, 3)
    # the mode at 0.3 once, then the flip, then ±π
    np.testing.assert_array_equal(best, poses[[1, 2, 5]])


def test_rotation_onto_z_levels_a_tilted_table_normal():
    from bctoolkit.estimators.registration import rotation_onto_z

    rng = np.random.default_rng(0)
    for _ in range(20):
        n = np.array([*rng.normal(0.0, 0.02, 2), 1.0])
        n /= np.linalg.norm(n)
        R = rotation_onto_z(n)
        np.testing.assert_allclose(R @ n, [0.0, 0.0, 1.0], atol=1e-15)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
        assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_array_equal(rotation_onto_z(np.array([0.0, 0.0, 1.0])), np.eye(3))
