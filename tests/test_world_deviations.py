"""The world's link-length error, peg tolerances and controller-executed approach
(bctoolkit.sim.as_built ``links``, ``peg``, ``approach``): each changes what it should and
nothing else; the model (IK, fk, the reported poses, X_TS) stays nominal."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import Polygon

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import ScenarioConfig, build, validate
from bctoolkit.core.observations import CameraIntrinsics
from bctoolkit.core.pose import to_se3
from bctoolkit.core.task import TaskModel
from bctoolkit.sim.as_built import (
    AsBuilt,
    AsBuiltConfig,
    approach_start,
    draw_as_built,
    scenario_stream,
    world_geometry,
)
from bctoolkit.sim.iiwa.world import IiwaWorld, X_TS_of, peg_piece_vertices

HOLE = [0.553, -0.004, 0.4]
OLD = ("parts", "camera", "mount", "kinematics")
NEW = ("links", "peg", "approach")


def draw(profile="realistic", seed=0, **cfg):
    g = build("geometry", {"kind": "rectangle_teeth"})
    rng = scenario_stream(g.cfg, np.asarray(HOLE, float), np.random.default_rng(seed))
    K = CameraIntrinsics.from_fov(64, 64, 0.6)
    return draw_as_built(AsBuiltConfig(**cfg), profile, g, K, rng), g


# ----------------------------------------------------------------------------- draws
def test_new_deviations_follow_the_profile_and_leave_the_other_draws_unchanged():
    full, _ = draw()
    assert full.links and full.peg and full.approach
    for p in ("ideal", "nominal"):  # the older profiles' records carry no new section
        assert draw(profile=p)[0].summary() == AsBuilt(p).summary()
    off, _ = draw(**{k: {"enabled": False} for k in NEW})
    assert all(getattr(off, k) == getattr(full, k) for k in OLD)
    assert not (off.links or off.peg or off.approach)
    for k in NEW:  # each alone on the ideal world: only its own section, the same draw
        only, _ = draw(profile="ideal", **{k: {"enabled": True}})
        assert getattr(only, k) == getattr(full, k)
        assert not any(getattr(only, o) for o in OLD + NEW if o != k)
    # turning an old deviation off leaves the new draws as they were
    fewer, _ = draw(**{k: {"enabled": False} for k in OLD})
    assert all(getattr(fewer, k) == getattr(full, k) for k in NEW)


def test_link_and_peg_draws_within_their_tolerances():
    dp = np.concatenate([draw(seed=s)[0].delta_p_joints.ravel() for s in range(40)])
    assert dp.shape == (40 * 24,)
    assert 1.6e-4 < np.std(dp) < 2.4e-4 and abs(np.mean(dp)) < 3e-5  # σ 0.2 mm per axis
    pegs = [draw(seed=s)[0].peg for s in range(40)]
    L = np.array([p["peg_length"] for p in pegs])
    assert np.all(np.abs(L - 0.06) <= 3e-4) and np.ptp(L) > 3e-4  # ISO 2768-m, 30-120 mm
    c = np.array([p["edge_break"] for p in pegs])
    assert np.all((c >= 1e-4) & (c <= 3e-4))
    assert draw(profile="nominal")[0].delta_p_joints is None


def test_world_geometry_takes_the_peg_length_and_nothing_else():
    d, g = draw(profile="ideal", peg={"enabled": True})
    gw = world_geometry(g, d)
    assert gw is not g and gw.peg_length == d.peg["peg_length"] != g.peg_length
    for k in ("clearance", "pocket_depth", "block_height", "chamfer"):
        assert getattr(gw, k) == getattr(g, k)
    assert g.peg_length == 0.06


def test_approach_start_known_answers():
    np.testing.assert_allclose(approach_start([0, 0, 1], [0, 0, 0], 0.01), [0, 0, 0.01])
    np.testing.assert_allclose(approach_start([0.1, 0, 0], [0, 0, 0], 0.01), [0.01, 0, 0])
    np.testing.assert_allclose(approach_start([0.004, 0, 0], [0, 0, 0], 0.01), [0.004, 0, 0])
    np.testing.assert_allclose(approach_start([0, 0, 0], [0, 0, 0], 0.01), [0, 0, 0.01])


def test_peg_edge_break_chamfers_only_the_outer_bottom_edge():
    square = np.array([[-0.01, -0.01], [0.01, -0.01], [0.01, 0.01], [-0.01, 0.01]])
    sharp = peg_piece_vertices(square, Polygon(square), 0.06, 0.0)
    assert len(sharp) == 8 and set(sharp[:, 2]) == {0.0, 0.06}
    v = peg_piece_vertices(square, Polygon(square), 0.06, 3e-4)
    bottom = v[v[:, 2] == 0.0]
    np.testing.assert_allclose(np.abs(bottom[:, :2]), 0.01 - 3e-4)
    assert np.sum(v[:, 2] == 3e-4) == 4  # the full section from z = c up
    # a piece's edge inside the peg (against its neighbour) stays sharp
    left = np.array([[-0.01, -0.01], [0.0, -0.01], [0.0, 0.01], [-0.01, 0.01]])
    b = peg_piece_vertices(left, Polygon(square), 0.06, 3e-4)
    b = b[b[:, 2] == 0.0]
    assert b[:, 0].max() == pytest.approx(0.0) and b[:, 0].min() == pytest.approx(-0.01 + 3e-4)


# ----------------------------------------------------------------------------- the world
@pytest.fixture(scope="module")
def worlds():
    g = build("geometry", {"kind": "rectangle_teeth"})
    K = CameraIntrinsics.from_fov(64, 64, 0.6)
    X_WO = to_se3(np.asarray(HOLE), g.block_height)
    dp = np.zeros((8, 3))
    dp[7] = [3e-4, -2e-4, 1e-4]  # the flange only: a known answer
    long = build("geometry", {"kind": "rectangle_teeth", "peg_length": 0.0603})
    out = {"nominal": IiwaWorld(g, X_WO, np.eye(4), K, renderer=False),
           "flange": IiwaWorld(g, X_WO, np.eye(4), K, renderer=False, joint_origin_error=dp),
           "peg": IiwaWorld(long, X_WO, np.eye(4), K, renderer=False, peg_length_model=0.06),
           "dp": dp}
    yield out
    for k in ("nominal", "flange", "peg"):
        out[k].close()


def test_link_error_moves_only_the_true_arm(worlds):
    nom, w = worlds["nominal"], worlds["flange"]
    X = to_se3(np.array([0.55, 0.01, 0.3]), 0.06)
    q = nom.solve_ik(X)
    np.testing.assert_array_equal(w.solve_ik(X), q)  # IK and fk are the nominal model's
    np.testing.assert_array_equal(w.fk(q), nom.fk(q))
    w.set_positions(q)
    nom.set_positions(q)
    np.testing.assert_array_equal(nom.X_WT_true(), nom.X_WT_ctrl())
    np.testing.assert_allclose(w.X_WT_ctrl(), nom.X_WT_true(), atol=1e-12)
    # a flange displaced by dp on link 7 moves the true tool by R_W7 dp, its rotation not at all
    R_W7 = nom.fk_flange(q)[:3, :3]
    np.testing.assert_allclose(w.X_WT_true()[:3, 3] - nom.X_WT_true()[:3, 3],
                               R_W7 @ worlds["dp"][7], atol=1e-12)
    np.testing.assert_allclose(w.X_WT_true()[:3, :3], nom.X_WT_true()[:3, :3], atol=1e-12)


def test_a_longer_peg_puts_the_true_tip_lower_and_the_model_tip_where_it_was(worlds):
    nom, w = worlds["nominal"], worlds["peg"]
    X = to_se3(np.array([0.55, 0.0, 0.0]), 0.06)
    q = nom.solve_ik(X)
    w.set_positions(q)
    np.testing.assert_allclose(w.fk(q), nom.fk(q), atol=1e-12)
    np.testing.assert_allclose(w.X_TS, X_TS_of(0.06))
    dz = nom.fk(q)[2, 3] - w.X_WT_true()[2, 3]
    assert dz == pytest.approx(3e-4, abs=1e-9)  # the tool points down: 0.3 mm lower
    # holding still under the controller (its model tip at the setpoint), nothing moves
    log = w.run_segment(w.X_WT_ctrl()[:3, 3], 1.0, 0.1, lambda *a: None)
    assert log.failure is None
    np.testing.assert_allclose(w.fk(w.q())[:3, 3], X[:3, 3], atol=2e-5)


# ----------------------------------------------------------------------------- the adapter
def adapter(profile, seed=7, **world):
    sc = validate(ScenarioConfig, {"hole_pose": HOLE,
                                   "world": {"kind": "drake_iiwa", "profile": profile, **world}})
    task = TaskModel.from_config(sc)
    return build("adapter", sc.world, sc, task, np.random.default_rng(seed)), task


def test_links_alone_report_the_nominal_pose_and_the_true_one_is_off():
    ad, task = adapter("ideal", as_built={"links": {"enabled": True}})
    try:
        assert ad.world_draw["links"] and not ad.world_draw["kinematics"]
        obs = ad.observe_depth()
        X_cmd = task.observe_X_WT()
        np.testing.assert_allclose(obs.X_WC @ np.linalg.inv(task.X_TC), X_cmd, atol=2e-6)
        assert np.linalg.norm(ad.world.X_WT_true()[:3, 3] - X_cmd[:3, 3]) > 2e-4
        c = ad.probe(ProbeAction(0.04, 0.0, 0.0))  # off the block
        np.testing.assert_array_equal(c.X_TS, X_TS_of(task.geometry.peg_length))
        np.testing.assert_allclose(c.X_WT[0, :3, :3], X_cmd[:3, :3], atol=1e-3)
    finally:
        ad.close()


def test_peg_alone_gives_the_world_the_true_peg_and_observations_the_nominal_mount():
    ad, task = adapter("ideal", as_built={"peg": {"enabled": True}})
    try:
        L = ad.world_draw["peg"]["peg_length"]
        assert ad.geometry_world.peg_length == L != task.geometry.peg_length
        assert ad.geometry_world.clearance == task.geometry.clearance
        assert ad.world.peg_edge_break == ad.world_draw["peg"]["edge_break"]
        c = ad.probe(ProbeAction(0.0, 0.0, 0.0))  # lands on the block top
        np.testing.assert_array_equal(c.X_TS, X_TS_of(task.geometry.peg_length))
        # the true tip stops on the top face; the reported (model) tip is off by the length error
        assert c.stop_reason.value == "force_threshold"
        z_rep = c.X_WT[-1, 2, 3]
        assert z_rep - task.hole_z == pytest.approx(L - task.geometry.peg_length, abs=1e-4)
    finally:
        ad.close()


def test_approach_alone_starts_the_probe_with_a_tracking_error():
    acts = [ProbeAction(0.01, 0.0, 0.0), ProbeAction(-0.01, 0.005, 0.2)]
    on, task = adapter("ideal", as_built={"approach": {"enabled": True}})
    off, _ = adapter("ideal")
    try:
        assert on.world_draw["approach"]["distance"] == 0.01 and "approach" not in off.world_draw
        for a in acts:
            c_on, c_off = on.probe(a), off.probe(a)
            e = np.linalg.norm(on.last_approach["error"])
            assert 1e-5 < e < 3e-3, on.last_approach  # the controller has not settled exactly
            assert off.last_approach is None
            # the reported start is the commanded probe start up to that error; without the
            # approach it is the commanded one exactly (ideal: no noise, no calibration error)
            X0 = task.probe_start_X_WT(a)
            np.testing.assert_allclose(c_off.X_WT[0, :3, 3], X0[:3, 3], atol=2e-5)
            np.testing.assert_allclose(c_on.X_WT[0, :3, 3], X0[:3, 3], atol=3e-3)
            assert c_on.stop_reason == c_off.stop_reason
            assert c_on.X_WT[-1, 2, 3] == pytest.approx(c_off.X_WT[-1, 2, 3], abs=1e-4)
    finally:
        on.close()
        off.close()


@pytest.mark.parametrize("profile", ["ideal", "nominal"])
def test_the_older_profiles_take_none_of_the_new_paths(profile):
    ad, task = adapter(profile)
    try:
        w = ad.world
        assert not w.model_differs and w.joint_origin_error is None and w.peg_edge_break == 0.0
        assert ad.geometry_world is task.geometry
        assert not any(k in ad.world_draw for k in NEW)
        ad.probe(ProbeAction(0.0, 0.0, 0.0))
        assert ad.last_approach is None
        np.testing.assert_array_equal(w.X_WT_ctrl(), w.X_WT_true())
    finally:
        ad.close()
