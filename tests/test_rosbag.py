"""ROS 2 bags: the ``rosbag`` adapter, the bag writer, ``export-bag`` and the round trip
(a simulated episode, exported, played back: the same estimates); one error per bag defect."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from bctoolkit.cli import app
from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import EpisodeConfig, ScenarioConfig, build, load_config, validate
from bctoolkit.core.errors import ConfigError, NotAvailableError, ObservationError
from bctoolkit.core.observations import ContactObservation, DepthObservation, StopReason
from bctoolkit.core.pose import to_se3
from bctoolkit.core.task import TaskModel
from bctoolkit.sim.bag_writer import BagWriter
from bctoolkit.sim.rosbag import BagTopics

HOLE = [0.553, -0.004, 0.4]
EPISODE = ["estimator.num_particles=64", "vision.frames=1", "budget.probes=2",
           "policy.kind=random", "policy.stop.enabled=false", "insert=true", "seed=3"]


# ----------------------------------------------------------------------------- synthetic bags
@pytest.fixture(scope="module")
def task_sc():
    sc = validate(ScenarioConfig, {"hole_pose": HOLE})
    return TaskModel.from_config(sc), sc


def _streams(task, rng: np.random.Generator):
    """A 16x12 depth frame (one missing pixel) and two probes of 6 and 4 samples."""
    K = task.intrinsics.scaled(16, 12)
    d = rng.uniform(0.2, 0.4, (12, 16))
    d[0, 0] = 0.0
    depth = DepthObservation(d, K, task.observe_X_WC(), d > 0, 0.0)
    probes = []
    for n, a, reason in ((6, ProbeAction(0.01, 0.0, 0.2), StopReason.FORCE_THRESHOLD),
                         (4, ProbeAction(-0.02, 0.005, 0.0), StopReason.MAX_DISPLACEMENT)):
        X_WT = np.stack([to_se3(np.array([0.55 + a.dx, a.dy, a.dtheta]), 0.05 - 1e-3 * i)
                         for i in range(n)])
        w = rng.normal(scale=0.1, size=(n, 6))
        w[-1, 2] = 10.0 if reason == StopReason.FORCE_THRESHOLD else 0.0
        probes.append(ContactObservation(np.arange(n) * 0.002, w, X_WT, reason, a,
                                         X_WT @ task.X_TC, np.eye(4), None))
    return depth, probes


def _write(path, task, rng, **kw):
    depth, probes = _streams(task, rng)
    bw = BagWriter(path, task.X_TC, **kw)
    bw.add_truth(HOLE, task.hole_z)
    bw.add_depth(depth)
    for p in probes:
        bw.add_probe(p)
    return bw, depth, probes


def _adapter(path, task, sc, **cfg):
    return build("adapter", {"kind": "rosbag", "path": str(path), **cfg}, sc, task,
                 np.random.default_rng(0))


@pytest.mark.parametrize("storage,encoding,atol", [("mcap", "64FC1", 0.0),
                                                   ("sqlite3", "32FC1", 3e-8),
                                                   ("mcap", "16UC1", 5e-4)])
def test_bag_yields_the_written_observations(tmp_path, task_sc, storage, encoding, atol):
    task, sc = task_sc
    bw, depth, probes = _write(tmp_path / "b", task, np.random.default_rng(1), storage=storage,
                               depth_encoding=encoding)
    bw.close()
    ad = _adapter(tmp_path / "b", task, sc)
    o = ad.observe_depth()
    assert o.intrinsics == depth.intrinsics and np.array_equal(o.valid, depth.valid)
    assert np.max(np.abs(o.depth - depth.depth)) <= atol
    np.testing.assert_allclose(o.X_WC, depth.X_WC, atol=1e-15)
    assert ad.recorded_actions == [p.action for p in probes]
    for p in reversed(probes):  # answered by action, in any order
        r = ad.probe(p.action)
        for name in ("t", "wrench_S", "X_WT", "X_WC", "X_TS"):
            np.testing.assert_allclose(getattr(r, name), getattr(p, name), atol=1e-15,
                                       err_msg=name)
        assert r.stop_reason == p.stop_reason and r.depth is None
    np.testing.assert_allclose(ad.ground_truth(), HOLE, atol=1e-15)
    with pytest.raises(NotAvailableError, match="open-loop"):
        ad.probe(probes[0].action)  # each recorded probe answers once
    with pytest.raises(NotAvailableError, match="vision frames"):
        ad.observe_depth()
    with pytest.raises(NotAvailableError, match="insert=false"):
        ad.insert(np.array(HOLE))


def test_probe_end_depth_and_truth_from_the_scenario(tmp_path, task_sc):
    task, sc = task_sc
    depth, probes = _streams(task, np.random.default_rng(2))
    p = probes[0]
    with_depth = ContactObservation(p.t, p.wrench_S, p.X_WT, p.stop_reason, p.action, p.X_WC,
                                    p.X_TS, depth)
    bw = BagWriter(tmp_path / "b", task.X_TC, depth_encoding="64FC1")
    bw.add_probe(with_depth)
    bw.close()
    ad = _adapter(tmp_path / "b", task, sc)
    assert ad.depths == []  # the end image is the probe's, not a vision frame
    r = ad.probe(p.action)
    assert np.array_equal(r.depth.depth, depth.depth)
    np.testing.assert_allclose(r.depth.X_WC, depth.X_WC, atol=1e-15)
    np.testing.assert_array_equal(ad.ground_truth(), HOLE)  # scenario.hole_pose
    no_truth = sc.model_copy(update={"hole_pose": None})
    with pytest.raises(NotAvailableError, match="scenario.hole_pose"):
        _adapter(tmp_path / "b", task, no_truth).ground_truth()


# ----------------------------------------------------------------------------- defects
def test_missing_topic_names_it_and_the_key(tmp_path, task_sc):
    task, sc = task_sc
    bw, *_ = _write(tmp_path / "b", task, np.random.default_rng(3),
                    topics=BagTopics(wrench="/ati/wrench"))
    bw.close()
    with pytest.raises(ConfigError, match=r"rosbag.topics.wrench: topic '/ft_sensor/wrench'"):
        _adapter(tmp_path / "b", task, sc)
    ad = _adapter(tmp_path / "b", task, sc, topics={"wrench": "/ati/wrench"})
    assert len(ad.probes) == 2


def test_wrong_message_type_is_a_config_error(tmp_path, task_sc):
    task, sc = task_sc
    bw, *_ = _write(tmp_path / "b", task, np.random.default_rng(3))
    bw.close()
    with pytest.raises(ConfigError, match="is tf2_msgs/msg/TFMessage, expected "
                                          "geometry_msgs/msg/WrenchStamped"):
        _adapter(tmp_path / "b", task, sc, topics={"wrench": "/tf"})


def test_wrong_depth_encoding(tmp_path, task_sc):
    task, sc = task_sc
    depth, probes = _streams(task, np.random.default_rng(4))
    bw = BagWriter(tmp_path / "b", task.X_TC)
    bw.add_depth(depth)
    rgb = bw.T["sensor_msgs/msg/Image"](header=bw.header(bw.cursor, "camera_depth_optical_frame"),
                                        height=2, width=2, encoding="rgb8", is_bigendian=0,
                                        step=6, data=np.zeros(12, dtype=np.uint8))
    bw.write_message("depth", rgb, bw.cursor)
    bw.add_probe(probes[0])
    bw.close()
    with pytest.raises(ObservationError, match=r"'/camera/depth/image_raw': image encoding "
                                               r"'rgb8' is not a depth encoding.*16UC1"):
        _adapter(tmp_path / "b", task, sc)


def test_stamps_going_back_in_time(tmp_path, task_sc):
    task, sc = task_sc
    bw, _, probes = _write(tmp_path / "b", task, np.random.default_rng(5))
    late = bw.T["geometry_msgs/msg/WrenchStamped"](
        header=bw.header(bw.cursor - 10**9, "ft_sensor"),
        wrench=bw.T["geometry_msgs/msg/Wrench"](force=bw.T["geometry_msgs/msg/Vector3"](
            x=0.0, y=0.0, z=0.0), torque=bw.T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)))
    bw.write_message("wrench", late, bw.cursor)
    bw.close()
    with pytest.raises(ObservationError, match=r"'/ft_sensor/wrench': header.stamp goes back "
                                               r"in time at message 10"):
        _adapter(tmp_path / "b", task, sc)


def test_probe_without_wrench_samples(tmp_path, task_sc):
    task, sc = task_sc
    bw, *_ = _write(tmp_path / "b", task, np.random.default_rng(6))
    start = bw.cursor + 10**9
    marker = {"action": [0.0, 0.0, 0.0], "start": start, "stop": start + 10**7,
              "stop_reason": "max_displacement"}
    bw.write_message("probe", bw.T["std_msgs/msg/String"](data=json.dumps(marker)), start)
    bw.close()
    with pytest.raises(ObservationError, match=r"probe 2 .* has no wrench samples on "
                                               r"'/ft_sensor/wrench'"):
        _adapter(tmp_path / "b", task, sc)


def test_bad_probe_marker_and_missing_bag(tmp_path, task_sc):
    task, sc = task_sc
    bw, *_ = _write(tmp_path / "b", task, np.random.default_rng(7))
    bw.write_message("probe", bw.T["std_msgs/msg/String"](data='{"action": [0, 0]}'), bw.cursor)
    bw.close()
    with pytest.raises(ObservationError, match="probe marker 2 is not valid .*KeyError"):
        _adapter(tmp_path / "b", task, sc, topics={"depth": None})
    with pytest.raises(ConfigError, match="does not exist; export one"):
        _adapter(tmp_path / "nope", task, sc)


# ----------------------------------------------------------------------------- round trip
@pytest.fixture(scope="module")
def live(tmp_path_factory):
    """A small episode of the simulated world (64 particles, 1 frame, 2 probes, insertion),
    exported losslessly (64FC1) as a bag."""
    from bctoolkit.experiments.export_bag import export_episode_bag

    d = tmp_path_factory.mktemp("rt")
    bag, res = export_episode_bag("configs/episode.yaml", EPISODE, d / "bag",
                                  episode_out=d / "live", depth_encoding="64FC1")
    return d, bag, res


def _playback_cfg(bag, extra=()):
    from bctoolkit.experiments.export_bag import open_loop_overrides

    ov = EPISODE + [f"scenario.world={{kind: rosbag, path: {bag}}}", *extra]
    return ov + open_loop_overrides(load_config(EpisodeConfig, "configs/episode.yaml", ov))


def test_round_trip_gives_the_live_estimates(live, tmp_path):
    from bctoolkit.experiments.episode import run_episode

    _, bag, res = live
    ov = _playback_cfg(bag)
    assert any(o.startswith("policy={kind: recorded") for o in ov)
    play = run_episode(load_config(EpisodeConfig, "configs/episode.yaml", ov), tmp_path,
                       figures=False)
    assert [s["phase"] for s in play.steps] == [s["phase"] for s in res.steps] == [
        "prior", "vision", "contact", "contact"]
    for a, b in zip(res.steps, play.steps):
        np.testing.assert_allclose(b["estimate"], a["estimate"], rtol=0, atol=1e-12)
        assert b.get("action") == a.get("action")
    assert play.summary["num_probes"] == 2
    assert play.summary["inserted"] == res.summary["inserted"]  # the recorded insertion
    assert play.summary["add_s_m"] == pytest.approx(res.summary["add_s_m"], abs=1e-12)


def test_bag_matches_the_hdf5_recording(live):
    from bctoolkit.sim.replay import read_recording

    d, bag, _ = live
    rec = read_recording(d / "live" / "recording.h5")
    sc = load_config(EpisodeConfig, "configs/episode.yaml", EPISODE).scenario
    ad = _adapter(bag, TaskModel.from_config(sc), sc)
    depths = [p for k, p in rec["events"] if k == "depth"]
    probes = [p for k, p in rec["events"] if k == "probe"]
    assert len(ad.depths) == len(depths) == 1 and len(ad.probes) == len(probes) == 2
    assert np.array_equal(ad.depths[0].depth, depths[0].depth)
    for r, p in zip(ad.probes, probes):
        assert r.action == p.action and r.stop_reason == p.stop_reason
        assert np.array_equal(r.wrench_S, p.wrench_S)
        np.testing.assert_allclose(r.t, p.t, rtol=0, atol=1.5e-9)  # whole-ns stamps
        np.testing.assert_allclose(r.X_WT, p.X_WT, rtol=0, atol=1e-14)
        np.testing.assert_allclose(r.X_WC, p.X_WC, rtol=0, atol=1e-14)
    np.testing.assert_allclose(ad.ground_truth(), rec["ground_truth"], atol=1e-15)


def test_bag_of_another_task_is_refused(live):
    _, bag, _ = live
    sc = load_config(EpisodeConfig, "configs/episode.yaml",
                     EPISODE + ["scenario.probe.force_threshold=3.0"]).scenario
    with pytest.raises(ConfigError, match="rosbag.path: .* different scenario.probe"):
        _adapter(bag, TaskModel.from_config(sc), sc)


def test_recorded_policy_replays_in_order_then_refuses(live):
    from bctoolkit.policies.recorded import RecordedPolicy

    _, bag, res = live
    pol = build("policy", {"kind": "recorded", "path": str(bag)}, None)
    assert isinstance(pol, RecordedPolicy)
    rng = np.random.default_rng(0)
    for step in res.steps[2:]:
        assert pol.candidates(None) == [ProbeAction.from_array(step["action"])]
        assert pol.select(None, [], rng) == ProbeAction.from_array(step["action"])
    assert pol.candidates(None) == []
    with pytest.raises(NotAvailableError, match="budget.probes <= 2"):
        pol.select(None, [], rng)
    over = _playback_cfg(bag, ["budget.probes=9"])
    assert over[-1] == "budget.probes=2"  # at most the recorded probes


def test_cli_export_recording_and_run_on_the_bag(live, tmp_path):
    d, _, res = live
    runner = CliRunner()
    r = runner.invoke(app, ["list", "adapter"])
    assert r.exit_code == 0 and "rosbag" in r.output
    bag = tmp_path / "from_h5"
    r = runner.invoke(app, ["export-bag", "--recording", str(d / "live" / "recording.h5"),
                            "--out", str(bag), "--storage", "sqlite3",
                            "--depth-encoding", "64FC1"])
    assert r.exit_code == 0, r.output
    assert (bag / "metadata.yaml").is_file() and list(bag.glob("*.db3"))
    args = ["run", "configs/episode.yaml", "--out", str(tmp_path / "play")]
    for o in EPISODE + [f"scenario.world={{kind: rosbag, path: {bag}}}", "policy.kind=map"]:
        args += ["--set", o]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    assert "open-loop playback" in r.output  # policy.kind=map replaced by the recording's
    s = json.loads((tmp_path / "play" / "summary.json").read_text())
    assert s["policy"] == "recorded" and s["num_probes"] == 2
    assert s["add_s_m"] == pytest.approx(res.summary["add_s_m"], abs=1e-12)
    r = runner.invoke(app, ["export-bag", "--out", str(bag)])
    assert r.exit_code == 1 and "not both or neither" in r.output


def test_rosbag_config_loads_and_plays_open_loop(live):
    from bctoolkit.experiments.export_bag import open_loop_overrides

    _, bag, _ = live
    cfg = load_config(EpisodeConfig, "configs/rosbag.yaml", [f"scenario.world.path={bag}"])
    assert cfg.scenario.world.kind == "rosbag" and cfg.insert is False
    assert open_loop_overrides(cfg) == [
        f"policy={{kind: recorded, path: {json.dumps(str(bag))}}}", "budget.probes=2"]


def test_tool_pose_from_joint_states_through_the_iiwa_kinematics(tmp_path, task_sc):
    from bctoolkit.sim.iiwa.world import IiwaWorld

    task, sc = task_sc
    world = IiwaWorld(task.geometry, task.X_WO(np.array([HOLE]))[0], task.X_TC,
                      task.intrinsics, renderer=False)
    rng = np.random.default_rng(8)
    q0 = world.q()
    Q = q0 + rng.normal(scale=0.02, size=(5, 7))
    X_WT = np.stack([world.fk(q) for q in Q])  # the world's own plant (arm, sensor, peg)
    a = ProbeAction(0.004, -0.002, 0.1)
    w = rng.normal(scale=0.1, size=(5, 6))
    obs = ContactObservation(np.arange(5) * 0.002, w, X_WT, StopReason.MAX_DISPLACEMENT, a,
                             X_WT @ task.X_TC, world.X_TS, None)
    world.close()
    bw = BagWriter(tmp_path / "b", task.X_TC, topics=BagTopics(tf="/tf_unused", depth=None))
    start = bw.cursor
    bw.add_probe(obs)
    names = [f"iiwa_joint_{i}" for i in range(7, 0, -1)]  # any order: matched by name
    for i, q in enumerate(Q):
        ns = start + round(obs.t[i] * 1e9)
        js = bw.T["sensor_msgs/msg/JointState"](
            header=bw.header(ns, ""), name=names, position=q[::-1].copy(),
            velocity=np.zeros(0), effort=np.zeros(0))
        bw.write_message("joint_states", js, ns)
    static = bw.transform_stamped(start, "iiwa_flange", "peg_tip", world.X_FT)
    bw.write_message("tf_static", bw.T["tf2_msgs/msg/TFMessage"](transforms=[static]), start)
    bw.close()
    with pytest.raises(ConfigError, match="rosbag.topics.tf: topic '/tf'"):
        _adapter(tmp_path / "b", task, sc, topics={"depth": None})
    ad = _adapter(tmp_path / "b", task, sc, topics={"depth": None}, tool_pose="joint_states")
    r = ad.probe(a)
    np.testing.assert_allclose(r.X_WT, X_WT, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.X_WC, X_WT @ task.X_TC, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.X_TS, world.X_TS, rtol=0, atol=1e-15)
