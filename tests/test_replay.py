"""Recording (HDF5) and the ``replay`` adapter; the scripted world run."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import ScenarioConfig, build, validate
from bctoolkit.core.errors import ConfigError, NotAvailableError, WorkspaceError
from bctoolkit.core.observations import StopReason
from bctoolkit.core.task import TaskModel
from bctoolkit.sim.replay import SCHEMA, read_recording

HOLE = [0.553, -0.004, 0.4]
ACTIONS = [ProbeAction(0.03, 0.0, 0.0), ProbeAction(0.003, -0.004, 0.4)]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "episode.h5"
    sc = validate(ScenarioConfig, {"hole_pose": HOLE, "world": {
        "kind": "drake_iiwa", "record": str(path), "depth_at_probe_end": True}})
    task = TaskModel.from_config(sc)
    ad = build("adapter", sc.world, sc, task, np.random.default_rng(3))
    depth = [ad.observe_depth(), ad.observe_depth()]
    probes = [ad.probe(a) for a in ACTIONS]
    with pytest.raises(WorkspaceError):
        ad.probe(ProbeAction(2.0, 0.0, 0.0))  # recorded as an error event; nothing lost
    ins = ad.insert(ad.ground_truth())
    gt = ad.ground_truth()
    ad.close()
    return path, sc, task, depth, probes, ins, gt


def _same_depth(a, b):
    assert np.array_equal(a.depth, b.depth) and np.array_equal(a.valid, b.valid)
    assert np.array_equal(a.X_WC, b.X_WC) and a.t == b.t and a.intrinsics == b.intrinsics


def test_schema_and_events_on_disk(recorded):
    path, *_ = recorded
    with h5py.File(path, "r") as f:
        assert f.attrs["schema"] == SCHEMA and f.attrs["schema_version"] == 1
        assert "drake_iiwa" in f.attrs["scenario_yaml"]
        types = [f["events"][k].attrs["type"] for k in sorted(f["events"])]
        probe = f["events"]["000002"]
        assert set(probe["truth"]) == {"X_WT", "contact_points_W", "contact_forces_W",
                                      "contact_cop_W", "contact_region_W"}
        assert f.attrs["n_events"] == len(types)
        np.testing.assert_array_equal(f["ground_truth"][()], HOLE)
    assert types == ["depth", "depth", "probe", "probe", "error", "insert"]


def test_replay_yields_identical_observations(recorded):
    path, sc, task, depth, probes, ins, gt = recorded
    rp = build("adapter", {"kind": "replay", "path": str(path)}, sc, task, np.random.default_rng(0))
    for d in depth:
        _same_depth(rp.observe_depth(), d)
    # probes are answered by action, in any order
    for a, o in reversed(list(zip(ACTIONS, probes, strict=True))):
        r = rp.probe(a)
        for name in ("t", "wrench_S", "X_WT", "X_WC", "X_TS"):
            assert np.array_equal(getattr(r, name), getattr(o, name)), name
        assert r.stop_reason == o.stop_reason and r.action == o.action
        _same_depth(r.depth, o.depth)
    assert rp.insert(gt) == ins
    np.testing.assert_array_equal(rp.ground_truth(), gt)


def test_replay_refuses_unrecorded_actions(recorded):
    path, sc, task, *_ = recorded
    rp = build("adapter", {"kind": "replay", "path": str(path)}, sc, task, np.random.default_rng(0))
    with pytest.raises(NotAvailableError, match="recorded actions"):
        rp.probe(ProbeAction(0.01, 0.01, 0.0))
    rp.probe(ACTIONS[0])
    with pytest.raises(NotAvailableError):  # each recorded probe answers once
        rp.probe(ACTIONS[0])
    rp.observe_depth(), rp.observe_depth()
    with pytest.raises(NotAvailableError, match="depth frames"):
        rp.observe_depth()
    with pytest.raises(NotAvailableError):
        rp.insert(np.zeros(3))


def test_replay_refuses_a_different_task(recorded):
    path, sc, task, *_ = recorded
    other = sc.model_copy(update={"probe": sc.probe.model_copy(update={"force_threshold": 3.0})})
    with pytest.raises(ConfigError, match="probe"):
        build("adapter", {"kind": "replay", "path": str(path)}, other, task,
              np.random.default_rng(0))
    build("adapter", {"kind": "replay", "path": str(path), "check_scenario": False}, other, task,
          np.random.default_rng(0))
    # the true pose and the world section are not part of the task
    same = sc.model_copy(update={"hole_pose": None})
    build("adapter", {"kind": "replay", "path": str(path)}, same, task, np.random.default_rng(0))


def test_replay_of_a_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        read_recording(tmp_path / "nope.h5")


def test_run_scripted_writes_recording_and_summary(tmp_path):
    from bctoolkit.sim.scripted import run_scripted

    rec = run_scripted("configs/scripted_probes.yaml", [
        "script.depth_frames=1", "script.probes=[[0.03, 0.0, 0.0], [0.0, 0.09, 0.0]]",
        "script.insert=null"], tmp_path)
    assert rec == tmp_path / "recording.h5" and rec.is_file()
    assert (tmp_path / "resolved_config.yaml").is_file()
    lines = [json.loads(x) for x in (tmp_path / "scripted_summary.json").read_text().splitlines()]
    data = read_recording(rec)
    kinds = [k for k, _ in data["events"]]
    assert kinds == ["depth", "probe", "probe"] == [x["event"] for x in lines]
    probes = [p for k, p in data["events"] if k == "probe"]
    assert probes[0].stop_reason == StopReason.FORCE_THRESHOLD  # top face
    assert probes[1].stop_reason == StopReason.MAX_DISPLACEMENT  # off the block
    assert [x["stop_reason"] for x in lines[1:]] == [p.stop_reason.value for p in probes]


def test_scripted_config_rejects_bad_probe(tmp_path):
    from bctoolkit.sim.scripted import run_scripted

    with pytest.raises(ConfigError, match="probes"):
        run_scripted("configs/scripted_probes.yaml", ["script.probes=[[0.0, 0.0]]"], tmp_path)
