"""The as-built world (bctoolkit.sim.as_built): per-scenario draws, the profiles, the world's own
instances, and that observations carry only the NOMINAL frames, intrinsics and mount."""

from __future__ import annotations

import numpy as np
import pytest

from bctoolkit.core.config import ScenarioConfig, build, validate
from bctoolkit.core.errors import ConfigError
from bctoolkit.core.observations import CameraIntrinsics
from bctoolkit.core.pose import to_se3
from bctoolkit.core.task import TaskModel
from bctoolkit.sim.as_built import (
    AsBuilt,
    AsBuiltConfig,
    correlated_field,
    deviation_on,
    distort_depth,
    draw_as_built,
    flying_pixels,
    scenario_stream,
    true_intrinsics,
    world_geometry,
    wrench_in_true_sensor_frame,
)

HOLE = [0.553, -0.004, 0.4]


def geometry(kind="rectangle_teeth"):
    return build("geometry", {"kind": kind})


def draw(kind="rectangle_teeth", pose=HOLE, seed=0, profile="realistic", **cfg):
    g = geometry(kind)
    rng = scenario_stream(g.cfg, np.asarray(pose, float), np.random.default_rng(seed))
    K = CameraIntrinsics.from_fov(64, 64, 0.6)
    return draw_as_built(AsBuiltConfig(**cfg), profile, g, K, rng), g


# ----------------------------------------------------------------------------- draws
def test_same_scenario_same_draw_and_distinct_scenarios_distinct_draws():
    a, _ = draw()
    assert a.summary() == draw()[0].summary()
    others = [draw(kind="arch")[0], draw(pose=[0.553, -0.004, 0.41])[0], draw(seed=1)[0]]
    for o in others:
        assert o.parts["clearance"] != a.parts["clearance"]
        assert o.camera["fx"] != a.camera["fx"]
        assert o.kinematics["delta_q"] != a.kinematics["delta_q"]


def test_profiles_switch_the_deviations():
    assert draw(profile="nominal")[0].summary() == AsBuilt("nominal").summary()
    assert draw(profile="ideal")[0].summary() == AsBuilt("ideal").summary()
    full = draw(profile="realistic")[0]
    assert full.parts and full.camera and full.mount and full.kinematics
    # an explicit switch wins over the profile, and one deviation's draw ignores the others'
    only, _ = draw(profile="nominal", mount={"enabled": True})
    assert only.mount == full.mount and not (only.parts or only.camera or only.kinematics)
    off, _ = draw(profile="realistic", camera={"enabled": False})
    assert not off.camera and off.parts == full.parts
    section = AsBuiltConfig().parts
    assert [deviation_on(section, p) for p in ("ideal", "nominal", "realistic")] == [
        False, False, True]


def test_part_draw_within_iso_2768_m_and_a_clearance_fit():
    for seed in range(20):
        d, g = draw(seed=seed)
        p = d.parts
        assert abs(p["pocket_depth"] - g.pocket_depth) <= 0.0002
        assert abs(p["block_height"] - g.block_height) <= 0.0003
        assert g.clearance - 0.0002 <= p["clearance"] <= g.clearance + 0.0002
        assert p["clearance"] >= 5e-5
        assert 0.0001 <= p["chamfer"] - g.chamfer <= 0.0003


def test_world_geometry_is_its_own_instance_and_the_nominal_one_is_unchanged():
    d, g = draw()
    before = g.summary()
    gw = world_geometry(g, d)
    assert gw is not g and g.summary() == before
    assert gw.clearance == pytest.approx(d.parts["clearance"])
    assert gw.chamfer == pytest.approx(d.parts["chamfer"])
    assert gw.pocket_profile.area > g.peg_profile.area
    assert world_geometry(g, AsBuilt("nominal")) is g


def test_true_intrinsics_only_when_the_camera_deviation_is_on():
    K = CameraIntrinsics.from_fov(64, 64, 0.6)
    assert true_intrinsics(K, AsBuilt("nominal")) is K
    d, _ = draw()
    Kt = true_intrinsics(K, d)
    assert (Kt.fx, Kt.cx) == (d.camera["fx"], d.camera["cx"]) and Kt.width == K.width
    assert abs(Kt.fx / K.fx - 1) < 0.03


# ----------------------------------------------------------------------------- image models
def test_distortion_known_answers():
    K = CameraIntrinsics(41, 41, 40.0, 40.0, 20.0, 20.0)
    v, u = np.mgrid[0:41, 0:41].astype(float)
    img = u + 100.0 * v  # every pixel names itself
    np.testing.assert_array_equal(distort_depth(img, K, 0.0), img)
    out = distort_depth(img, K, 0.3)
    assert out[20, 20] == img[20, 20]  # the centre does not move
    # k1 > 0 pushes points outward: the distorted pixel (u, v) = (40, 20) (x_d = 0.5) shows the
    # undistorted point x_u with x_u (1 + 0.3 x_u²) = 0.5
    x_u = min(r.real for r in np.roots([0.3, 0.0, 1.0, -0.5]) if abs(r.imag) < 1e-12)
    assert out[20, 40] == img[20, round(20 + 40 * x_u)] == img[20, 39]


def test_flying_pixels_only_at_edges_and_between_the_two_sides():
    d = np.full((10, 10), 0.2)
    d[:, 5:] = 0.25
    rng = np.random.default_rng(0)
    np.testing.assert_array_equal(flying_pixels(d, 0.0, 0.004, rng), d)
    out = flying_pixels(d, 1.0, 0.004, rng)
    changed = out != d
    assert changed[:, 4:6].all() and not changed[:, :4].any() and not changed[:, 6:].any()
    assert np.all((out >= 0.2) & (out <= 0.25))


def test_correlated_field_unit_variance_and_correlated_neighbours():
    f = correlated_field((128, 128), 1.5, np.random.default_rng(3))
    assert np.std(f) == pytest.approx(1.0)
    rho = np.corrcoef(f[:, :-1].ravel(), f[:, 1:].ravel())[0, 1]
    assert rho > 0.6
    white = np.random.default_rng(3).standard_normal((128, 128))
    assert abs(np.corrcoef(white[:, :-1].ravel(), white[:, 1:].ravel())[0, 1]) < 0.05


def test_wrench_in_true_sensor_frame_known_answers():
    w = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    np.testing.assert_array_equal(wrench_in_true_sensor_frame(w, np.eye(4)), w)
    X = np.eye(4)
    X[:3, 3] = [0.0, 0.0, 0.01]  # the true origin 1 cm along z: τ' = τ − p × f
    np.testing.assert_allclose(wrench_in_true_sensor_frame(w, X),
                               [1, 2, 3, 0.1 + 0.02, 0.2 - 0.01, 0.3])
    R = np.eye(4)
    R[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # S' = S rotated 90° about z
    np.testing.assert_allclose(wrench_in_true_sensor_frame(w, R)[:3], [2, -1, 3])


# ----------------------------------------------------------------------------- the adapter
def adapter(profile, seed=7, **world):
    sc = validate(ScenarioConfig, {"hole_pose": HOLE,
                                   "world": {"kind": "drake_iiwa", "profile": profile, **world}})
    task = TaskModel.from_config(sc)
    return build("adapter", sc.world, sc, task, np.random.default_rng(seed)), task


def test_ideal_true_and_another_profile_is_refused():
    with pytest.raises(ConfigError, match="ideal: true contradicts profile"):
        adapter("realistic", ideal=True)


def test_nominal_profile_builds_the_nominal_world():
    ad, task = adapter("nominal")
    try:
        assert ad.geometry_world is task.geometry and ad.K_true is task.intrinsics
        np.testing.assert_array_equal(ad.X_WO, to_se3(np.asarray(HOLE), task.hole_z))
        assert ad.X_SSt is None and not ad.delta_q.any()
        assert ad.world_draw["profile"] == "nominal" and ad.world_draw["parts"] == {}
    finally:
        ad.close()


def test_the_recording_holds_the_profile_and_the_draw(tmp_path):
    import json

    import h5py

    ad, _ = adapter("realistic", record=str(tmp_path / "rec.h5"))
    try:
        draw = ad.world_draw
    finally:
        ad.close()
    with h5py.File(tmp_path / "rec.h5") as f:
        rec = json.loads(f.attrs["world_draw_json"])
    assert rec == json.loads(json.dumps(draw)) and rec["profile"] == "realistic"
    assert rec["kinematics"]["delta_q"] == draw["kinematics"]["delta_q"]


@pytest.fixture(scope="module")
def realistic():
    ad, task = adapter("realistic")
    yield ad, task
    ad.close()


def test_observations_carry_only_the_nominal_frames_intrinsics_and_mount(realistic):
    from bctoolkit.core.actions import ProbeAction
    from bctoolkit.sim.iiwa.world import X_TS_of

    ad, task = realistic
    d = ad.world_draw
    assert d["parts"] and d["camera"] and d["mount"] and d["kinematics"]
    assert ad.K_true != task.intrinsics and ad.X_SSt is not None
    obs = ad.observe_depth()
    assert obs.intrinsics == task.intrinsics
    # the reported camera pose is the commanded tool pose (encoder noise aside) with the
    # NOMINAL hand-eye; the true camera is elsewhere (hand-eye, kinematic error)
    X_cmd = task.observe_X_WT()
    np.testing.assert_allclose(obs.X_WC @ np.linalg.inv(task.X_TC), X_cmd, atol=2e-4)
    assert np.linalg.norm(ad.world.X_WC_true()[:3, 3] - obs.X_WC[:3, 3]) > 5e-4
    c = ad.probe(ProbeAction(0.04, 0.0, 0.0))  # well off the block
    np.testing.assert_array_equal(c.X_TS, X_TS_of(task.geometry.peg_length))
    np.testing.assert_allclose(c.X_WC, c.X_WT @ task.X_TC)


def test_kinematic_error_is_an_uncalibrated_arms_absolute_accuracy(realistic):
    ad, task = realistic
    errs = []
    for x, y in ((0.54, -0.01), (0.56, 0.01), (0.553, -0.004)):
        X_cmd = to_se3(np.array([x, y, 0.3]), task.hole_z + 0.01)
        ad._place(X_cmd)
        errs.append(np.linalg.norm(ad.world.X_WT_true()[:3, 3] - X_cmd[:3, 3]))
    assert 2e-4 < np.mean(errs) < 5e-3, errs


def test_insertion_is_physical_on_the_as_built_world(realistic):
    """Inserting where the robot (its nominal kinematics) sees the true hole succeeds; 4 mm off
    (beyond what the rim chamfer and the compliance guide in) it does not."""
    ad, task = realistic
    x = np.asarray(HOLE, float)
    X0 = to_se3(x, task.hole_z + 0.01)
    ad._place(X0)
    X_true = ad.world.X_WT_true()
    apparent = x.copy()
    apparent[:2] += X0[:2, 3] - X_true[:2, 3]  # the commanded pose whose true pose is the hole's
    apparent[2] += np.arctan2(X0[1, 0], X0[0, 0]) - np.arctan2(X_true[1, 0], X_true[0, 0])
    res = ad.insert(apparent)
    assert res.success, res
    assert res.final_depth >= 0.6 * ad.geometry_world.pocket_depth
    miss = ad.insert(apparent + [0.004, 0.0, 0.0])
    assert not miss.success


# ----------------------------------------------------------------------------- ideal floor
IDEAL_FLOOR_MM = {"smc": 1.0, "gtsam": 2.0, "planar_icp": 0.5}


@pytest.mark.slow
@pytest.mark.parametrize("kind", sorted(IDEAL_FLOOR_MM))
def test_estimators_reach_their_noise_free_floor_on_the_ideal_world(kind):
    """On the ideal world (no noise, no calibration error) what remains is model mismatch:
    the renderer's pixel grid, the contact model against the world's compliant hydroelastic
    contact and friction (floors: docs/world-gap.md)."""
    from pathlib import Path

    from bctoolkit.core.config import EpisodeConfig, load_config
    from bctoolkit.experiments.episode import run_episode

    policy = {"smc": "info_gain", "gtsam": "map", "planar_icp": "map"}[kind]
    probes = 0 if kind == "planar_icp" else 4
    cfg = load_config(EpisodeConfig, Path(__file__).parents[1] / "configs" / "episode.yaml",
                      ["scenario.world.profile=ideal", f"estimator.kind={kind}",
                       f"policy.kind={policy}", f"budget.probes={probes}", "vision.frames=2",
                       "seed=100"] + (["estimator.num_particles=600"] if kind == "smc" else []))
    res = run_episode(cfg, None, record=False, figures=False)
    assert res.summary["world"]["profile"] == "ideal"
    assert res.summary["world"]["hand_eye"]["translation"] == [0.0, 0.0, 0.0]
    assert res.summary["add_s_m"] * 1e3 < IDEAL_FLOOR_MM[kind], res.summary["add_s_m"]


def test_true_sensor_wrench_map_equals_the_frame_change():
    """The precomputed (6, 6) map gives wrench_in_true_sensor_frame's answer."""
    from bctoolkit.sim.as_built import true_sensor_wrench_map
    from bctoolkit.sim.noise import rotation_from_rotvec

    rng = np.random.default_rng(5)
    X = np.eye(4)
    X[:3, :3] = rotation_from_rotvec(rng.normal(0, 0.05, 3))
    X[:3, 3] = rng.normal(0, 0.002, 3)
    A = true_sensor_wrench_map(X)
    for w in rng.normal(0, 5, (4, 6)):
        np.testing.assert_allclose(A @ w, wrench_in_true_sensor_frame(w, X), atol=1e-12)
