"""ICP baselines (``ransac_icp``, ``kiss_icp``) and the shared planar registration.

Scans are ray-cast from the nominal hole mesh with open3d (``icp.raycast_depth``), so these
tests do not depend on the batched renderer. ``BoxPocketGeometry`` is a small asymmetric
block-with-pocket implementing the geometry API attributes the baselines use; the other
baseline tests import it from here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bctoolkit.core.actions import PoseBounds
from bctoolkit.core.config import PluginConfig
from bctoolkit.core.pose import yaw_distance
from bctoolkit.core.task import TaskModel, look_at


class BoxPocketGeometry:
    """Block [x0, x1] × [y0, y1] × [-h, 0] (in O) minus a centred rectangular pocket
    (2a × 2b, depth d). The block is off-centre, so no yaw maps it onto itself."""

    name = "box_pocket_test"

    def __init__(self, x=(-0.03, 0.045), y=(-0.025, 0.035), h=0.04, a=0.011, b=0.007, d=0.02):
        import shapely.geometry as sg

        self.x, self.y, self.block_height, self.a, self.b, self.pocket_depth = x, y, h, a, b, d
        self.block_footprint = sg.box(x[0], y[0], x[1], y[1])
        self.pocket_profile = sg.box(-a, -b, a, b)
        self.symmetry = np.array([0.0])
        self.clearance, self.chamfer, self.peg_length = 0.0005, 0.0, 0.05
        self._mesh = None

    def hole_mesh(self):
        import trimesh

        if self._mesh is None:
            blk = trimesh.creation.box(extents=[self.x[1] - self.x[0], self.y[1] - self.y[0], self.block_height])
            blk.apply_translation([0.5 * (self.x[0] + self.x[1]), 0.5 * (self.y[0] + self.y[1]), -0.5 * self.block_height])
            pk = trimesh.creation.box(extents=[2 * self.a, 2 * self.b, 2 * self.pocket_depth])
            self._mesh = blk.difference(pk)
        return self._mesh

    @staticmethod
    def _box_sdf(p, lo, hi):
        c, e = 0.5 * (lo + hi), 0.5 * (hi - lo)
        q = np.abs(p - c) - e
        return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(np.max(q, axis=-1), 0.0)

    def signed_distance(self, points_O):
        p = np.asarray(points_O, dtype=np.float64)
        blk = self._box_sdf(p, np.array([self.x[0], self.y[0], -self.block_height]), np.array([self.x[1], self.y[1], 0.0]))
        pk = self._box_sdf(p, np.array([-self.a, -self.b, -self.pocket_depth]), np.array([self.a, self.b, 1.0]))
        return np.maximum(blk, -pk)

    def sample_hole_surface(self, n, rng):
        import trimesh

        m = self.hole_mesh()
        pts, fi = trimesh.sample.sample_surface(m, int(n), seed=rng)
        return np.asarray(pts), np.asarray(m.face_normals[fi])


def make_task(geometry=None, half_xy=0.015, half_theta=math.pi, center=(0.55, 0.0, 0.0)) -> TaskModel:
    """The default scenario's nominal task (as ``TaskModel.from_config`` builds it) on ``geometry``."""
    from bctoolkit.core.observations import CameraIntrinsics

    g = geometry or BoxPocketGeometry()
    bounds = PoseBounds.around(center, half_xy, half_theta)
    p_TC, look = np.array([0.0, -0.06, 0.08]), np.array([0.0, 0.0, -0.12])
    X_TC = np.eye(4)
    X_TC[:3, 3] = p_TC
    X_TC[:3, :3] = look_at(p_TC, look)
    return TaskModel(g, bounds, CameraIntrinsics.from_fov(64, 64, 0.6), X_TC, bounds.center,
                     0.01, 0.02, 5.0, 0.02, 0.12)


@pytest.fixture(scope="module")
def task():
    return make_task()


def _cfg(cls, **kw):
    return cls.Config(**kw)


# ----------------------------------------------------------------------------- fixture sanity
def test_box_pocket_sdf_zero_on_sampled_surface(task):
    rng = np.random.default_rng(0)
    p, n = task.geometry.sample_hole_surface(500, rng)
    assert np.max(np.abs(task.geometry.signed_distance(p))) < 1e-7
    # stepping along the outward normal goes outside (positive), inward goes inside
    assert np.all(task.geometry.signed_distance(p + 1e-4 * n) > 0)
    assert np.all(task.geometry.signed_distance(p - 1e-4 * n) < 0)


# ----------------------------------------------------------------------------- registration
TRUE_POSES = [np.array([0.556, -0.004, 0.7]), np.array([0.545, 0.007, -2.9])]


@pytest.mark.parametrize("pose", TRUE_POSES)
def test_planar_multistart_recovers_pose_within_1mm_1deg(task, pose):
    from bctoolkit.estimators.icp import PlanarRegistration, RegistrationConfig, raycast_depth

    obs = raycast_depth(task, pose)
    reg = PlanarRegistration(RegistrationConfig(), task)
    res = reg.register(obs, task.bounds)
    assert res.ok and res.n_points > 200
    assert np.linalg.norm(res.pose[:2] - pose[:2]) < 1e-3
    assert yaw_distance(res.pose[2], pose[2]) < math.radians(1.0)


def test_ransac_icp_estimator_recovers_pose_and_ignores_contact(task):
    from bctoolkit.core.actions import ProbeAction
    from bctoolkit.core.observations import ContactObservation
    from bctoolkit.estimators.icp import RansacICPEstimator, raycast_depth

    pose = TRUE_POSES[0]
    est = RansacICPEstimator(_cfg(RansacICPEstimator), task)
    assert est.uses_contact is False
    est.reset(task.bounds, np.random.default_rng(1))
    prior = est.belief()
    assert prior.cov[0, 0] > 1e-5  # no registration yet: broad
    d = est.update(raycast_depth(task, pose))
    assert d["registered"]
    e = est.estimate()
    assert np.linalg.norm(e[:2] - pose[:2]) < 1e-3 and yaw_distance(e[2], pose[2]) < math.radians(1.0)
    b = est.belief()
    assert np.allclose(np.sqrt(np.diag(b.cov)), est.cfg.sigma)
    obs_c = ContactObservation(np.zeros(1), np.zeros((1, 6)), np.eye(4)[None], "max_displacement",
                               ProbeAction(0.0, 0.0))
    assert "ignored" in est.update(obs_c)
    assert np.allclose(est.estimate(), e)


def test_registration_reports_empty_scene(task):
    """A frame that sees only the table (block far away): no registration, belief stays broad."""
    from bctoolkit.estimators.icp import RansacICPEstimator, raycast_depth

    est = RansacICPEstimator(_cfg(RansacICPEstimator), task)
    est.reset(task.bounds, np.random.default_rng(0))
    d = est.update(raycast_depth(task, np.array([0.9, 0.4, 0.0])))
    assert d["registered"] is False
    assert est.belief().cov[2, 2] > 1.0


def test_kiss_icp_refines_to_known_pose(task):
    from bctoolkit.estimators.icp import KissICPEstimator, raycast_depth

    pose = TRUE_POSES[1]
    est = KissICPEstimator(_cfg(KissICPEstimator), task)
    est.reset(task.bounds, np.random.default_rng(2))
    d = est.update(raycast_depth(task, pose))
    assert d["registered"] and d["method"] == "kiss_icp"
    e = est.estimate()
    assert np.linalg.norm(e[:2] - pose[:2]) < 1e-3 and yaw_distance(e[2], pose[2]) < math.radians(1.0)


def test_kiss_icp_from_center_converges_for_small_offset(task):
    """From the prior centre (no global search), KISS refinement (6-DoF point-to-point) gets
    close when the offset is small. It is looser than the planar point-to-plane ICP here: on
    this view it settles ~1.5 mm off in x with a 1e-3 rad tilt (a weakly constrained
    direction for point-to-point), so the bound is 2 mm."""
    from bctoolkit.estimators.icp import KissICPEstimator, raycast_depth

    pose = np.array([0.553, 0.002, 0.05])
    est = KissICPEstimator(_cfg(KissICPEstimator, initial_guess="center"), task)
    est.reset(PoseBounds.around((0.55, 0.0, 0.0), 0.01, 0.3), np.random.default_rng(3))
    est.update(raycast_depth(task, pose))
    e = est.estimate()
    start_err = np.linalg.norm(np.array([0.55, 0.0]) - pose[:2])
    assert np.linalg.norm(e[:2] - pose[:2]) < min(2e-3, 0.5 * start_err)
    assert yaw_distance(e[2], pose[2]) < math.radians(1.0)


@pytest.mark.slow
def test_fpfh_ransac_variant_runs_and_returns_planar_pose(task):
    """FPFH+RANSAC is the textbook variant; on single views it may flip (FIELD-NOTES), so only
    check that it runs and returns a finite planar pose near the block."""
    from bctoolkit.estimators.icp import PlanarRegistration, RegistrationConfig, raycast_depth

    pose = TRUE_POSES[0]
    reg = PlanarRegistration(RegistrationConfig(method="fpfh_ransac", ransac_iterations=20000), task)
    res = reg.register(raycast_depth(task, pose), task.bounds)
    assert res.ok and np.all(np.isfinite(res.pose))
    assert np.linalg.norm(res.pose[:2] - pose[:2]) < 0.05


def test_config_rejects_unknown_keys():
    from bctoolkit.core.errors import ConfigError
    from bctoolkit.core.config import validate
    from bctoolkit.estimators.icp import RansacICPEstimator

    with pytest.raises(ConfigError, match="unknown key"):
        validate(RansacICPEstimator.Config, {"kind": "ransac_icp", "sigmaa": [1, 1, 1]})
    assert issubclass(RansacICPEstimator.Config, PluginConfig)
