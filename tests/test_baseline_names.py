"""Baselines under their true names: ``ransac_icp`` is the paper's RANSAC+ICP (FPFH + RANSAC,
then ICP, on the plane, no table levelling), ``planar_icp`` the planar multi-start ICP on the
levelled cloud, and the UKF / GTSAM vision measurement switches between them by config."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_baseline_task

from bctoolkit.core.config import build, validate
from bctoolkit.estimators.registration import raycast_depth

POSE = np.array([0.556, -0.004, 0.7])


@pytest.fixture(scope="module")
def task():
    return make_baseline_task()


def test_registration_defaults_name_the_method():
    from bctoolkit.estimators.icp import PlanarICPEstimator, RansacICPEstimator

    r = RansacICPEstimator.Config().registration
    p = PlanarICPEstimator.Config().registration
    assert (r.method, r.table_align) == ("fpfh_ransac", False)
    assert (p.method, p.table_align) == ("planar_multistart", True)
    # a partial registration section keeps the plugin's own defaults
    r2 = validate(RansacICPEstimator.Config, {"kind": "ransac_icp",
                                              "registration": {"yaw_starts": 8}}).registration
    assert (r2.method, r2.table_align, r2.yaw_starts) == ("fpfh_ransac", False, 8)


def test_ransac_icp_runs_fpfh_ransac_and_planar_icp_the_multistart(task):
    rng = np.random.default_rng(0)
    out = {}
    for kind in ("ransac_icp", "planar_icp"):
        est = build("estimator", {"kind": kind}, task)
        est.reset(task.bounds, rng)
        d = est.update(raycast_depth(task, POSE))
        out[kind] = (d, est.estimate())
    d, e = out["ransac_icp"]
    assert d["registered"] and d["method"] == "fpfh_ransac"
    assert np.all(np.isfinite(e)) and np.linalg.norm(e[:2] - POSE[:2]) < 0.05
    d, e = out["planar_icp"]
    assert d["registered"] and d["method"] == "planar_multistart"
    assert np.linalg.norm(e[:2] - POSE[:2]) < 1e-3


@pytest.mark.parametrize("kind", ["manifold_ukf", "gtsam"])
def test_ukf_and_gtsam_registration_switch(task, kind):
    """Default: the planar multi-start (today's); registration.method switches the feed."""
    default = build("estimator", {"kind": kind}, task)
    assert default.reg.cfg.method == "planar_multistart" and default.reg.cfg.table_align
    est = build("estimator", {"kind": kind,
                              "registration": {"method": "fpfh_ransac", "table_align": False}},
                task)
    assert est.reg.cfg.method == "fpfh_ransac" and not est.reg.cfg.table_align
    est.reset(task.bounds, np.random.default_rng(1))
    est.update(raycast_depth(task, POSE))
    assert np.all(np.isfinite(est.estimate()))
