"""The Drake iiwa world: kinematics, F/T, guarded probes, insertion, depth, errors.

The world is built once for the module (about 1-2 s); each probe simulates ≲ 1.5 s.
"""

from __future__ import annotations

import numpy as np
import pytest

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import ScenarioConfig, build, validate
from bctoolkit.core.errors import ConfigError, SimulationError, WorkspaceError
from bctoolkit.core.observations import ContactObservation, DepthObservation, StopReason
from bctoolkit.core.pose import compose, relative, to_se3
from bctoolkit.core.task import TaskModel

HOLE = [0.553, -0.004, 0.4]  # true hole pose (x, y, θ) of the test world


def make_adapter(tmp_path=None, **world):
    cfg = {"kind": "drake_iiwa", **world}
    if tmp_path is not None:
        cfg["record"] = str(tmp_path / "rec.h5")
    sc = validate(ScenarioConfig, {"hole_pose": HOLE, "world": cfg})
    task = TaskModel.from_config(sc)
    return build("adapter", sc.world, sc, task, np.random.default_rng(7)), task


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    ad, task = make_adapter(tmp_path_factory.mktemp("world"))
    yield ad, task
    ad.close()


def action_at(task, offset_O):
    """The probe action that puts the peg at planar pose ``offset_O`` in the (true) hole frame."""
    tool = compose(np.asarray(HOLE), np.asarray(offset_O, float))
    return ProbeAction.from_array(relative(task.reference, tool))


# ----------------------------------------------------------------------------- kinematics
def test_flange_height_at_zero_matches_public_model(world):
    ad, _ = world
    X = ad.world.fk_flange(np.zeros(7))
    np.testing.assert_allclose(X[:3, 3], [0.0, 0.0, 1.306], atol=1e-12)  # 360+420+400+126 mm


def test_tool_points_down_and_peg_chain(world):
    ad, _ = world
    w = ad.world
    q = w.solve_ik(to_se3(np.array([0.55, 0.0, 0.7]), 0.06))
    X_WT, X_WF = w.fk(q), w.fk_flange(q)
    # the peg tip is sensor height + peg length below the flange, along world -z
    np.testing.assert_allclose(X_WF[:3, 3] - X_WT[:3, 3], [0, 0, w.hw.sensor_height + w.peg_length],
                               atol=1e-6)
    np.testing.assert_allclose(X_WT[:3, 2], [0, 0, 1], atol=2e-5)


@pytest.mark.parametrize("yaw", [-np.pi, -1.6, 0.0, 1.6, np.pi - 1e-3])
def test_ik_peg_down_across_workspace_bounds(world, yaw):
    ad, task = world
    lo, hi = task.bounds.lo, task.bounds.hi
    for x in (lo[0] - 0.03, hi[0] + 0.03):
        for y in (lo[1] - 0.03, hi[1] + 0.03):
            X_goal = to_se3(np.array([x, y, yaw]), task.hole_z + task.approach_height)
            q = ad.world.solve_ik(X_goal)
            assert np.all(q >= ad.world.q_lo) and np.all(q <= ad.world.q_hi)
            np.testing.assert_allclose(ad.world.fk(q), X_goal, atol=1e-5)


def test_unreachable_probe_raises_workspace_error_and_is_recorded(world):
    ad, _ = world
    n0 = ad.recorder.n
    with pytest.raises(WorkspaceError, match="IK failed"):
        ad.probe(ProbeAction(1.5, 0.0, 0.0))
    assert ad.recorder.n == n0 + 1  # an "error" event


# ----------------------------------------------------------------------------- F/T
def test_ft_at_rest_untared_is_minus_mg_and_tared_is_zero(world):
    ad, task = world
    w = ad.world
    w.teleport(task.probe_start_X_WT(ProbeAction(0.0, 0.0, 0.0)))
    samples = []
    w.run_segment(w.X_WT_true()[:3, 3], 1.0, 0.05, lambda t, wr, q, p, log: samples.append(wr))
    f = np.mean(samples[-10:], axis=0)
    mg = w.m_peg * 9.81
    # the sensor holds the peg up; S's z points down the tool (ATI convention) -> -m g
    np.testing.assert_allclose(f[:3], [0.0, 0.0, -mg], atol=2e-3 * mg)
    ad._settle_and_tare()
    y = np.array([ad.ft.measure(wr, ad.dt) for wr in samples[-20:]])
    assert np.all(np.abs(y[:, :3].mean(axis=0)) < 0.05)  # N, ~ noise σ / √n + drift
    assert abs(np.mean(y[:, 2]) + mg) > 0.5 * mg  # the tare removed the weight


# ----------------------------------------------------------------------------- probes
def test_probe_over_top_face_stops_at_top_face(world):
    ad, task = world
    a = action_at(task, [0.028, 0.0, 0.0])  # footprint mostly on the top face, off the pocket
    obs = ad.probe(a)
    assert isinstance(obs, ContactObservation)
    assert obs.stop_reason == StopReason.FORCE_THRESHOLD
    assert np.linalg.norm(obs.wrench_S[-1, :3]) > task.force_threshold
    assert abs(obs.X_WT[-1, 2, 3] - task.hole_z) < 5e-4
    assert obs.t[0] >= 0.0 and len(obs.t) == len(obs.X_WT) == len(obs.wrench_S)
    # contact pushes the peg up: the sensor pushes it down, +z in S (S z is down)
    assert obs.wrench_S[-1, 2] > 0
    # before contact the tared reading is ~0
    assert np.all(np.abs(obs.wrench_S[: len(obs.t) // 2, :3]) < 0.5)
    np.testing.assert_allclose(obs.X_TS[:3, 3], [0, 0, task.geometry.peg_length])
    np.testing.assert_allclose(obs.X_WC, obs.X_WT @ task.X_TC)


def test_probe_aligned_with_pocket_descends_below_top(world):
    ad, task = world
    obs = ad.probe(action_at(task, [0.0, 0.0, 0.0]))
    assert obs.stop_reason == StopReason.MAX_DISPLACEMENT
    z_start = task.hole_z + task.approach_height
    assert obs.X_WT[-1, 2, 3] < task.hole_z - 0.005
    assert abs((z_start - obs.X_WT[-1, 2, 3]) - task.max_displacement) < 5e-4


def test_probe_off_block_reaches_max_displacement(world):
    ad, task = world
    obs = ad.probe(action_at(task, [0.075, 0.0, 0.0]))
    assert obs.stop_reason == StopReason.MAX_DISPLACEMENT
    assert np.all(np.linalg.norm(obs.wrench_S[:, :3], axis=1) < task.force_threshold)


def test_probe_yaw_misaligned_over_pocket_hits_rim(world):
    ad, task = world
    obs = ad.probe(action_at(task, [0.0, 0.0, 0.5]))  # rotated peg does not fit
    assert obs.stop_reason == StopReason.FORCE_THRESHOLD
    assert abs(obs.X_WT[-1, 2, 3] - task.hole_z) < 5e-4


# ----------------------------------------------------------------------------- insertion
def test_insert_at_true_pose_succeeds(world):
    ad, _ = world
    r = ad.insert(np.asarray(HOLE))
    assert r.success, r
    assert r.reason == "success" and r.final_depth >= 0.5 * ad.task.geometry.pocket_depth


def test_insert_5mm_off_fails(world):
    ad, _ = world
    r = ad.insert(np.asarray(HOLE) + [0.005, 0.0, 0.0])
    assert not r.success
    assert r.final_depth < 1e-3 and r.max_force > 5.0


# ----------------------------------------------------------------------------- depth
def test_depth_sees_the_pocket(world):
    ad, task = world
    obs = ad.observe_depth()
    assert isinstance(obs, DepthObservation)
    K = obs.intrinsics
    v, u = np.nonzero(obs.valid)
    z = obs.depth[v, u]
    p_C = np.stack([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z, np.ones_like(z)])
    X_OW = np.linalg.inv(to_se3(np.asarray(HOLE), task.hole_z))
    p_O = (X_OW @ obs.X_WC @ p_C)[:3].T
    g = task.geometry
    from shapely import contains_xy

    in_pocket = contains_xy(g.pocket_profile.buffer(-0.003), p_O[:, 0], p_O[:, 1])
    on_top = (contains_xy(g.block_footprint.buffer(-0.004), p_O[:, 0], p_O[:, 1])
              & ~contains_xy(g.pocket_profile.buffer(0.004), p_O[:, 0], p_O[:, 1]))
    in_pocket &= p_O[:, 2] < 0.05  # not the peg tip (in view above the pocket)
    assert in_pocket.sum() > 10 and on_top.sum() > 50
    assert np.median(z[in_pocket]) > np.median(z[on_top]) + 0.5 * g.pocket_depth
    assert abs(np.median(p_O[in_pocket, 2]) + g.pocket_depth) < 3e-3
    assert abs(np.median(p_O[on_top, 2])) < 3e-3  # top face at z_O = 0 (hand-eye error ≲ mm)
    assert not np.all(obs.valid)  # dropouts exist
    # the peg tip is in view at the top edge with the default camera mount (render_peg: true)
    assert np.any(z[v < 8] < 0.1) and not np.any(z[v > 16] < 0.1)


# ----------------------------------------------------------------------------- errors
def test_wall_clock_guard_raises_simulation_error(world):
    ad, _ = world
    n0 = ad.recorder.n
    old = ad.world.wall_clock_limit
    ad.world.wall_clock_limit = 1e-9
    try:
        with pytest.raises(SimulationError, match="wall-clock"):
            ad.probe(ProbeAction(0.0, 0.0, 0.0))
    finally:
        ad.world.wall_clock_limit = old
    assert ad.recorder.n == n0 + 1
    ad.probe(ProbeAction(0.03, 0.0, 0.0))  # the world still works afterwards


def test_nan_state_raises_simulation_error(world):
    ad, task = world
    w = ad.world
    w.teleport(task.probe_start_X_WT(ProbeAction(0.0, 0.0, 0.0)))
    x = w.plant_ctx.get_mutable_discrete_state_vector()
    x.SetAtIndex(7 + 3, np.nan)  # a joint velocity
    with pytest.raises(SimulationError, match="not finite"):
        w.run_segment(w.X_WT_true()[:3, 3], 1.0, 0.01, lambda *a: None)
    # divergence in the middle of a segment (NaN injected after the 3rd step)
    q_ok = w.solve_ik(task.observe_X_WT())
    w.set_positions(q_ok)
    n = [0]

    def inject(t, wr, q, p, log):
        n[0] += 1
        if n[0] == 3:
            w.plant_ctx.get_mutable_discrete_state_vector().SetAtIndex(7 + 3, np.nan)

    with pytest.raises(SimulationError, match="NaN|diverged"):
        w.run_segment(w.X_WT_true()[:3, 3], 1.0, 0.05, inject)
    w.set_positions(q_ok)
    assert np.all(np.isfinite(w.X_WT_true()))
    assert ad.probe(action_at(task, [0.028, 0.0, 0.0])).in_contact  # usable again


def test_bad_world_config_is_a_config_error():
    with pytest.raises(ConfigError, match="stifness"):
        validate(ScenarioConfig, {"world": {"kind": "drake_iiwa", "physics": {"stifness": 1.0}}})


def test_same_seed_same_world_observations():
    obs = []
    for _ in range(2):
        ad, task = make_adapter()
        obs.append((ad.ground_truth(), ad.X_TC_true, ad.observe_depth(),
                    ad.probe(ProbeAction(0.03, 0.0, 0.0))))
        ad.close()
    (g0, c0, d0, p0), (g1, c1, d1, p1) = obs
    assert np.array_equal(g0, g1) and np.array_equal(c0, c1)
    assert np.array_equal(d0.depth, d1.depth) and np.array_equal(d0.X_WC, d1.X_WC)
    assert np.array_equal(p0.wrench_S, p1.wrench_S) and np.array_equal(p0.X_WT, p1.X_WT)


def test_sampled_hole_pose_lies_in_bounds_and_hand_eye_error_is_applied():
    sc = validate(ScenarioConfig, {"hole_pose": None, "world": {"kind": "drake_iiwa"}})
    task = TaskModel.from_config(sc)
    ad = build("adapter", sc.world, sc, task, np.random.default_rng(11))
    try:
        assert task.bounds.contains(ad.ground_truth()[None])[0]
        assert not np.allclose(ad.X_TC_true, task.X_TC)  # the world's camera is not the nominal one
        assert np.linalg.norm(ad.X_TC_true[:3, 3] - task.X_TC[:3, 3]) < 0.01
    finally:
        ad.close()


def test_ideal_world_has_exact_sensors():
    ad, task = make_adapter(ideal=True)
    try:
        obs = ad.probe(action_at(task, [0.028, 0.0, 0.0]))
        np.testing.assert_array_equal(ad.X_TC_true, task.X_TC)
        # no encoder noise: the observed start pose is the commanded one (IK tolerance)
        np.testing.assert_allclose(obs.X_WT[0][:3, 3], task.probe_start_X_WT(obs.action)[:3, 3],
                                   atol=1e-5)
        free = obs.wrench_S[: len(obs.t) // 2, :3]
        # tared and noise-free: only the peg's inertia as the descent starts (m a ≲ 0.3 N)
        assert np.all(np.abs(free) < 0.3)
        assert np.all(np.abs(free[len(free) // 2:]) < 0.02)  # steady descent
        d = ad.observe_depth()
        clean = ad.world.render_depth()
        hit = np.isfinite(clean) & (clean > 0)
        np.testing.assert_array_equal(d.valid, hit)
        np.testing.assert_array_equal(d.depth[hit], clean[hit])
        # known answer: the table plane z_W = 0 seen from a pose with the block out of view,
        # pixel centres at integer (u, v) as in CameraIntrinsics
        w = ad.world
        w.teleport(to_se3(np.array([0.45, 0.15, 0.3]), 0.12))
        depth, X, K = w.render_depth(), w.X_WC_true(), task.intrinsics
        v, u = np.mgrid[0:K.height, 0:K.width]
        ray_W = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones(u.shape)], -1) @ X[:3, :3].T
        z_plane = -X[2, 3] / ray_W[..., 2]
        table = np.isfinite(depth) & (np.abs(depth - z_plane) < 0.01)  # (not the peg tip)
        assert table.mean() > 0.8
        np.testing.assert_allclose(depth[table], z_plane[table], atol=2e-6)
    finally:
        ad.close()


def test_observed_poses_carry_encoder_noise(world):
    ad, task = world
    obs = ad.probe(action_at(task, [0.075, 0.0, 0.0]))
    X_cmd = task.probe_start_X_WT(obs.action)
    err = np.linalg.norm(obs.X_WT[0][:3, 3] - X_cmd[:3, 3])
    assert 1e-7 < err < 5e-4  # tens of µm: encoder offset + white noise through the kinematics
    steps = np.linalg.norm(np.diff(obs.X_WT[:, :3, 3], axis=0), axis=1)
    assert np.all(steps < 1e-3)


@pytest.mark.slow
def test_point_contact_world_probes_and_inserts():
    ad, task = make_adapter(physics={"contact": "point"})
    try:
        top = ad.probe(action_at(task, [0.028, 0.0, 0.0]))
        assert top.stop_reason == StopReason.FORCE_THRESHOLD
        assert abs(top.X_WT[-1, 2, 3] - task.hole_z) < 5e-4
        pocket = ad.probe(action_at(task, [0.0, 0.0, 0.0]))
        assert pocket.stop_reason == StopReason.MAX_DISPLACEMENT
        assert ad.insert(np.asarray(HOLE)).success
        assert not ad.insert(np.asarray(HOLE) + [0.0, 0.005, 0.0]).success
    finally:
        ad.close()


def test_top_face_contact_wrench_locates_the_true_centre_of_pressure(world):
    """The F/T wrench of a flat landing on the top face puts the centre of pressure where the
    world's (hydroelastic) contact forces act, inside the overlap of the peg's bottom face and
    the top face; not at a corner as point contact does."""
    ad, task = world
    obs = ad.probe(action_at(task, [0.028, 0.0, 0.0]))
    w = obs.wrench_S[-1]
    R_TS, p_TS = obs.X_TS[:3, :3], obs.X_TS[:3, 3]
    f_T = -(R_TS @ w[:3])  # force of the block on the peg, in T
    tau_T = -(R_TS @ w[3:]) + np.cross(p_TS, f_T)  # moment about the tip centre
    # contact on the bottom face z_T = 0: tau = p x f with p = (x, y, 0)
    x_c, y_c = -tau_T[1] / f_T[2], tau_T[0] / f_T[2]
    tr = ad.last_probe_truth
    pts, fs = tr["contact_points_W"], tr["contact_forces_W"]
    cop_W = (fs[:, 2:3] * pts).sum(axis=0) / fs[:, 2].sum()  # force-weighted patch centroids
    cop_T = (np.linalg.inv(tr["X_WT"]) @ np.r_[cop_W, 1.0])[:3]
    np.testing.assert_allclose([x_c, y_c], cop_T[:2], atol=1.5e-3)  # (the peg's inertia)
    # the exact centre of pressure (resultant wrench incl. each patch's moment)
    assert tr["contact_cop_W"].shape == (1, 3)
    exact_T = (np.linalg.inv(tr["X_WT"]) @ np.r_[tr["contact_cop_W"][0], 1.0])[:3]
    assert abs(exact_T[2]) < 5e-4  # on the bottom face
    np.testing.assert_allclose([x_c, y_c], exact_T[:2], atol=1.0e-3)
    # the peg (x_T ∈ [-15, 15] mm) sits at x_O = 28 mm; the top face spans x_O ∈ [15.5, 40] mm
    # (pocket + clearance to block edge): the overlap is x_T ∈ [-12.5, 12] mm
    assert -12.5e-3 < cop_T[0] < 12e-3 and -12.5e-3 < x_c < 12e-3
    assert abs(cop_T[0]) < 8e-3 and abs(y_c) < 5e-3  # well inside, not at a corner


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["rectangle", "ellipse", "ellipse_teeth", "arch"])
def test_every_geometry_pocket_probe_and_symmetric_insertions(kind):
    sc = validate(ScenarioConfig, {"geometry": {"kind": kind}, "hole_pose": HOLE,
                                   "world": {"kind": "drake_iiwa"}})
    task = TaskModel.from_config(sc)
    ad = build("adapter", sc.world, sc, task, np.random.default_rng(0))
    try:
        assert ad.probe(action_at(task, [0.0, 0.0, 0.0])).stop_reason == StopReason.MAX_DISPLACEMENT
        assert ad.probe(action_at(task, [0.03, 0.0, 0.0])).stop_reason == StopReason.FORCE_THRESHOLD
        for s in task.geometry.symmetry:  # the peg fits at every symmetric yaw
            assert ad.insert(np.asarray(HOLE) + [0.0, 0.0, s]).success
        if len(task.geometry.symmetry) == 1:
            assert not ad.insert(np.asarray(HOLE) + [0.0, 0.0, np.pi]).success
    finally:
        ad.close()


def test_probe_ground_truth_contacts(world):
    ad, task = world
    obs = ad.probe(action_at(task, [0.028, 0.0, 0.0]))
    tr = ad.last_probe_truth
    assert abs(tr["X_WT"][2, 3] - obs.X_WT[-1, 2, 3]) < 3e-4  # observed vs true stop height
    pts, fs = tr["contact_points_W"], tr["contact_forces_W"]
    assert len(pts) >= 1
    assert np.all(np.abs(pts[:, 2] - task.hole_z) < 5e-4)  # on the top face
    assert fs[:, 2].sum() > 0  # the block pushes the peg up
    region = tr["contact_region_W"]  # contact-surface vertices: on the top face, around the CoP
    assert len(region) >= 3 and np.all(np.abs(region[:, 2] - task.hole_z) < 5e-4)
    lo, hi = region[:, :2].min(0), region[:, :2].max(0)
    cop_xy = tr["contact_cop_W"][0, :2]
    assert np.all(lo - 1e-4 <= cop_xy) and np.all(cop_xy <= hi + 1e-4)
    # the true contact force balances the sensor's (tared) force on the peg, within the
    # peg's inertia at the impact: f_contact ≈ -R_WS f_S
    R_WS = (tr["X_WT"] @ obs.X_TS)[:3, :3]
    np.testing.assert_allclose(fs.sum(axis=0)[2], -(R_WS @ obs.wrench_S[-1, :3])[2], rtol=0.15)
    off = ad.probe(action_at(task, [0.075, 0.0, 0.0]))
    assert off.stop_reason == StopReason.MAX_DISPLACEMENT
    assert len(ad.last_probe_truth["contact_points_W"]) == 0
    assert ad.last_probe_truth["contact_cop_W"].shape == (0, 3)
    assert ad.last_probe_truth["contact_region_W"].shape == (0, 3)


def test_guarded_probe_slows_down_near_the_top_face_and_stops_quasi_statically(world):
    """The task's descent schedule: 20 mm/s in free space, 5 mm/s within 2 mm of the nominal
    top face, so the landing is slow: the true contact force at the stop stays within 3x the
    5 N threshold (a 20 mm/s landing reads 6-60 N)."""
    ad, task = world
    obs = ad.probe(action_at(task, [0.028, 0.0, 0.0]))
    assert obs.stop_reason == StopReason.FORCE_THRESHOLD
    assert np.all(np.diff(obs.t) > 0)  # one sample per plant step, none repeated at the switches
    z = obs.X_WT[:, 2, 3] - task.hole_z
    t = obs.t

    def speed(lo, hi):
        sel = (z > lo) & (z < hi)
        return -np.polyfit(t[sel], z[sel], 1)[0]

    assert abs(speed(0.004, 0.007) - task.speed) < 0.3 * task.speed
    assert speed(0.0, 0.0003) < 1.2 * task.contact_speed  # the landing itself
    f_true = np.linalg.norm(ad.last_probe_truth["contact_forces_W"].sum(axis=0))
    assert task.force_threshold <= f_true + 0.5 and f_true < 3.0 * task.force_threshold


def test_descent_free_speed_below_the_top_band_and_the_old_timing_stays_reachable(world):
    """``descent_free_speed`` (default 0.05 m/s) runs the pocket dip faster below the top face's
    slow band and ``descent_brake_after``; null keeps ``probe.speed`` (the older world);
    ``physics.time_step: 0.004`` gives 4 ms samples. All stop by max displacement at the same
    depth (within 0.3 mm: the arm's lag at the stop)."""
    ad, task = world
    old, _ = make_adapter(descent_free_speed=None)
    coarse, _ = make_adapter(physics={"time_step": 0.004})
    try:
        a = action_at(task, [0.0, 0.0, 0.0])
        obs = {"default": ad.probe(a), "old": old.probe(a), "coarse": coarse.probe(a)}
    finally:
        old.close()
        coarse.close()

    def speed(o, lo, hi):
        z = o.X_WT[:, 2, 3] - task.hole_z
        sel = (z > lo) & (z < hi)
        return -np.polyfit(o.t[sel], z[sel], 1)[0]

    assert ad.cfg.descent_free_speed == 0.05 and ad.cfg.physics.time_step == 0.002
    for o in obs.values():
        assert o.stop_reason == StopReason.MAX_DISPLACEMENT
        assert abs(o.X_WT[-1, 2, 3] - obs["old"].X_WT[-1, 2, 3]) < 3e-4
        assert abs(speed(o, 0.004, 0.007) - task.speed) < 0.3 * task.speed  # above the band
    for k in ("default", "coarse"):
        assert abs(speed(obs[k], -0.0095, -0.006) - 0.05) < 0.015  # free speed in the pocket
    assert abs(speed(obs["old"], -0.0095, -0.006) - task.speed) < 0.3 * task.speed
    assert obs["default"].t[-1] < obs["old"].t[-1] - 0.15
    assert np.allclose(np.diff(obs["default"].t), 0.002)  # one sample per step, none repeated
    assert np.allclose(np.diff(obs["old"].t), 0.002)
    assert np.allclose(np.diff(obs["coarse"].t), 0.004)


def test_insertion_free_speed_keeps_the_outcome(world):
    """``insert.free_speed`` runs the setpoint faster down to ``free_band`` above the block top:
    the same outcome, depth and forces as the single-speed insertion (null), in less time."""
    ad, task = world
    old, _ = make_adapter(insert={"free_speed": None})
    try:
        for pose in (np.asarray(HOLE), np.asarray(HOLE) + [0.005, 0.0, 0.0]):
            r_new, r_old = ad.insert(pose), old.insert(pose)
            assert r_new.reason == r_old.reason
            assert abs(r_new.final_depth - r_old.final_depth) < 2e-4
            assert r_new.duration < r_old.duration - 0.15
    finally:
        old.close()
