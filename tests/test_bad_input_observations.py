"""Issue 17, bad inputs to observations, configs, estimators and recordings: each is refused
with a typed error naming the field and the fix (or converted explicitly), and valid inputs
keep working. Fast: no Drake world."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import make_baseline_task
from pydantic import Field

from bctoolkit.core.actions import PoseBounds, ProbeAction
from bctoolkit.core.config import (
    EpisodeConfig,
    StrictModel,
    build,
    dump_yaml,
    load_config,
    validate,
)
from bctoolkit.core.errors import ConfigError, NotAvailableError, ObservationError
from bctoolkit.core.observations import (
    CameraIntrinsics,
    ContactObservation,
    DepthObservation,
    StopReason,
)

ROOT = Path(__file__).resolve().parents[1]
K = CameraIntrinsics.from_fov(8, 6, 0.8)
X_WC = np.eye(4)
X_WC[:3, 3] = [0.55, 0.0, 0.3]
METRES = np.full((6, 8), 0.25)  # a wrist camera 25 cm above its scene


# ----------------------------------------------------------------------------- depth units
def test_float_metres_are_accepted_float32_too():
    a = DepthObservation(METRES, K, X_WC)
    b = DepthObservation.from_raw(METRES.astype(np.float32), K, X_WC)
    c = DepthObservation.from_raw(METRES.astype(np.float32), K, X_WC, encoding="32FC1")
    assert a.valid.all() and b.valid.all() and c.valid.all()
    np.testing.assert_allclose(b.depth, a.depth, atol=1e-7)


def test_uint16_millimetres_need_an_explicit_encoding_or_scale():
    mm = np.full((6, 8), 250, dtype=np.uint16)
    mm[0, 0] = 0  # ROS 16UC1: 0 = no return
    with pytest.raises(ObservationError, match=r"DepthObservation\.depth.*uint16.*16UC1"):
        DepthObservation.from_raw(mm, K, X_WC)
    with pytest.raises(ObservationError, match=r"DepthObservation\.depth: dtype uint16.*from_raw"):
        DepthObservation(mm, K, X_WC)
    for obs in (DepthObservation.from_raw(mm, K, X_WC, encoding="16UC1"),
                DepthObservation.from_raw(mm, K, X_WC, depth_scale=1e-3)):
        assert not obs.valid[0, 0] and obs.valid.sum() == 47
        np.testing.assert_allclose(obs.depth[obs.valid], 0.25)


@pytest.mark.parametrize("image, what", [
    (np.full((6, 8), 1, dtype=np.int32), "int32"),
    (np.ones((6, 8), dtype=bool), "bool"),
])
def test_int32_and_bool_images_are_refused(image, what):
    with pytest.raises(ObservationError, match=rf"DepthObservation\.depth: dtype {what}"):
        DepthObservation(image, K, X_WC)
    with pytest.raises(ObservationError, match=rf"DepthObservation\.depth: dtype {what}.*metres"):
        DepthObservation.from_raw(image, K, X_WC)


def test_float_millimetres_are_outside_the_working_range():
    mm = METRES * 1000.0
    for make in (DepthObservation, DepthObservation.from_raw):
        with pytest.raises(ObservationError,
                           match=r"working range \[0.05, 5\] m.*250.*depth_scale"):
            make(mm, K, X_WC)
    obs = DepthObservation.from_raw(mm, K, X_WC, depth_scale=1e-3)
    np.testing.assert_allclose(obs.depth, METRES)


def test_a_few_out_of_range_returns_become_missing_and_the_range_is_the_cameras():
    d = METRES.copy()
    d[0, :3] = [9.0, 0.01, 7.0]  # a minority: sensor out-of-range returns
    obs = DepthObservation.from_raw(d, K, X_WC)
    assert obs.valid.sum() == 45 and not obs.valid[0, :3].any()
    far = CameraIntrinsics.from_fov(8, 6, 0.8, near=0.5, far=20.0)
    assert DepthObservation(np.full((6, 8), 12.0), far, X_WC).valid.all()
    assert far.scaled(4, 3).far == 20.0
    with pytest.raises(ObservationError, match="near < far"):
        CameraIntrinsics.from_fov(8, 6, 0.8, near=2.0, far=1.0)


def test_encoding_must_match_the_dtype_and_be_known():
    with pytest.raises(ObservationError, match="'16UC1' is uint16.*float64"):
        DepthObservation.from_raw(METRES, K, X_WC, encoding="16UC1")
    with pytest.raises(ObservationError, match="encoding 'mono8' is not one of"):
        DepthObservation.from_raw(METRES, K, X_WC, encoding="mono8")
    with pytest.raises(ObservationError, match="depth_scale must be a finite number > 0"):
        DepthObservation.from_raw(METRES, K, X_WC, depth_scale=-1.0)


# ----------------------------------------------------------------------------- intrinsics
def test_from_fov_of_pi_is_refused():
    with pytest.raises(ObservationError, match=r"from_fov: fov_y must be in \(0, "):
        CameraIntrinsics.from_fov(64, 64, math.pi)
    with pytest.raises(ObservationError, match=r"CameraIntrinsics\.fx: focal length 2e-15 px"):
        CameraIntrinsics(64, 64, 2e-15, 2e-15, 31.5, 31.5)


@pytest.mark.parametrize("args, field", [
    ((64, 64, 55.0, 1.0, 31.5, 31.5), "fy"),  # 176° vertical field of view
    ((64, 64, 300.0, 55.0, 31.5, 31.5), r"fx/fy"),  # pixel aspect 5.5
    ((64, 64, 55.0, 55.0, 31.5, True), "cy"),  # a boolean is not a number
])
def test_implausible_intrinsics_are_refused(args, field):
    with pytest.raises(ObservationError, match=rf"CameraIntrinsics\.{field}"):
        CameraIntrinsics(*args)


# ----------------------------------------------------------------------------- contact
def _contact(force=(0.0, 0.0, -5.0), xyz=(0.55, 0.0, 0.05), reason="force_threshold"):
    X = np.tile(np.eye(4), (3, 1, 1))
    X[:, :3, 3] = xyz
    w = np.tile([*force, 0.0, 0.0, 0.0], (3, 1))
    return ContactObservation(np.array([0.0, 0.1, 0.2]), w, X, reason, ProbeAction(0.0, 0.0))


def test_a_force_stop_without_any_force_is_refused():
    assert _contact().in_contact
    assert _contact(force=(0, 0, 0), reason="max_displacement").stop_reason == \
        StopReason.MAX_DISPLACEMENT
    with pytest.raises(ObservationError, match=r"wrench_S: stop_reason is force_threshold.*0 N"):
        _contact(force=(0.0, 0.0, 0.0))


def test_a_tool_pose_far_from_the_robot_is_refused():
    with pytest.raises(ObservationError, match=r"X_WT: pose 0 is 5 m from the robot base"):
        _contact(xyz=(5.0, 0.0, 0.0))


# ----------------------------------------------------------------------------- numeric config
@pytest.mark.parametrize("override, field", [
    ("estimator.num_particles=true", "estimator.num_particles"),
    ("scenario.probe.force_threshold=.inf", "scenario.probe.force_threshold"),
    ("scenario.probe.max_displacement=inf", "scenario.probe.max_displacement"),
    ("estimator.beta_depth=+inf", "estimator.beta_depth"),
    ("scenario.camera.observe_height=.inf", "scenario.camera.observe_height"),
    ("scenario.bounds.half_xy=.nan", "scenario.bounds.half_xy"),
    ("estimator.kernel_sigma=[true, 0.001, 0.03]", "estimator.kernel_sigma"),
    ("budget.probes=false", "budget.probes"),
])
def test_numeric_fields_refuse_booleans_and_non_finite_values(override, field):
    with pytest.raises(ConfigError, match=rf"{field}: (expected a number, got a boolean|must "
                                          rf"be a finite number)"):
        load_config(EpisodeConfig, None, [override])


def test_plugin_fields_and_lists_of_numbers_refuse_them_too():
    with pytest.raises(ConfigError, match="sigma_vision.0: must be a finite number"):
        build("estimator", {"kind": "manifold_ukf", "sigma_vision": [math.inf, 0.002, 0.03]})
    with pytest.raises(ConfigError, match="top_k: expected a number, got a boolean"):
        build("policy", {"kind": "info_gain", "top_k": True})


def test_valid_numbers_and_booleans_still_validate():
    cfg = load_config(EpisodeConfig, None, ["estimator.num_particles=300", "insert=false",
                                            "estimator.weight_correction=false"])
    assert cfg.estimator.num_particles == 300 and cfg.insert.enabled is False
    assert cfg.estimator.weight_correction is False
    assert validate(EpisodeConfig, cfg.model_dump(mode="json")) == cfg


class _WithInfinity(StrictModel):
    limit: float = Field(1.0, gt=0, allow_inf_nan=True, description="s; inf: no limit")


def test_a_field_may_opt_in_to_infinity():
    assert _WithInfinity(limit=math.inf).limit == math.inf


# ----------------------------------------------------------------------------- nested plugins
@pytest.mark.parametrize("override, where", [
    ("estimator.depth_likelihood.kind=dpeth", "estimator.depth_likelihood"),
    ("estimator.joint_likelihood.kind=jiont", "estimator.joint_likelihood"),
    ("estimator.joint_likelihood.depth.kind=dpeth", "estimator.joint_likelihood"),
])
def test_a_typo_in_a_nested_likelihood_kind_fails_at_validation(override, where):
    with pytest.raises(ConfigError, match=rf"{where}: .*unknown likelihood '\w+'; valid "
                                          rf"likelihood names: .*Did you mean"):
        load_config(EpisodeConfig, None, [override])


def test_nested_sections_fail_when_the_estimator_is_built_and_keep_their_form():
    with pytest.raises(ConfigError, match="depth_likelihood: invalid 'depth' likelihood "
                                          "section: pixel_strid: unknown key"):
        build("estimator", {"kind": "smc", "depth_likelihood": {"kind": "depth",
                                                                "pixel_strid": 2}}, None)
    with pytest.raises(ConfigError, match="likelihood: unknown likelihood 'joitn'"):
        build("policy", {"kind": "info_gain", "likelihood": {"kind": "joitn"}}, None)
    cfg = build("estimator", {"kind": "smc", "depth_likelihood": "depth"}, None).cfg
    assert cfg.depth_likelihood == {"kind": "depth"}  # dumped as written, not expanded


def test_run_refuses_a_nested_typo_before_running(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, "-m", "bctoolkit.cli", "run", str(ROOT / "configs/episode.yaml"),
         "--set", "estimator.depth_likelihood.kind=dpeth", "--out", str(tmp_path / "run")],
        capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode != 0 and "Traceback" not in out.stderr
    assert "Did you mean 'depth'" in out.stderr and not (tmp_path / "run").exists()


# ----------------------------------------------------------------------------- estimator reset
@pytest.fixture(scope="module")
def task():
    return make_baseline_task()


@pytest.mark.parametrize("kind", ["smc", "pf", "manifold_ukf", "gtsam", "ransac_icp",
                                  "kiss_icp"])
def test_reset_names_its_bad_argument(task, kind):
    pytest.importorskip({"gtsam": "gtsam", "kiss_icp": "kiss_icp"}.get(kind, "numpy"))
    est = build("estimator", {"kind": kind}, task)
    with pytest.raises(ConfigError, match=r"reset bounds: expected a PoseBounds.*NoneType"):
        est.reset(None, None)
    with pytest.raises(ConfigError, match=r"reset rng: expected a np\.random\.Generator"):
        est.reset(task.bounds, 0)
    est.reset(PoseBounds.around([0.55, 0.0, 0.0], 0.01), np.random.default_rng(1))


# ----------------------------------------------------------------------------- recordings
def _recording(path: Path) -> Path:
    from bctoolkit.sim.replay import Recorder

    rec = Recorder(path, None, [0.55, 0.0, 0.0])
    rec.add_depth(DepthObservation(METRES, K, X_WC))
    rec.add_probe(_contact())
    rec.close()
    return path


@pytest.fixture(scope="module")
def recording_bytes(tmp_path_factory) -> bytes:
    return _recording(tmp_path_factory.mktemp("rec") / "ok.h5").read_bytes()


BROKEN = {"empty": (lambda b: b"", "empty"),
          "truncated": (lambda b: b[: len(b) // 2], "truncated"),
          "not_hdf5": (lambda b: b"episode,ok\n1,2\n", "not an HDF5 file")}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_a_broken_recording_is_a_typed_error_naming_the_file(tmp_path, recording_bytes, case):
    from bctoolkit.sim.replay import read_recording

    cut, why = BROKEN[case]
    path = tmp_path / "recording.h5"
    path.write_bytes(cut(recording_bytes))
    with pytest.raises(ConfigError, match=rf"{path}.*{why}"):
        read_recording(path)
    with pytest.raises(ConfigError, match=rf"replay\.path: recording '{path}'.*{why}"):
        build("adapter", {"kind": "replay", "path": str(path)})


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_diagnose_reports_a_broken_recording_in_one_line(tmp_path, recording_bytes, case,
                                                         capsys):
    from bctoolkit.experiments.diagnose import main

    cut, why = BROKEN[case]
    (tmp_path / "resolved_config.yaml").write_text(dump_yaml(EpisodeConfig()))
    (tmp_path / "recording.h5").write_bytes(cut(recording_bytes))
    assert main([str(tmp_path), "50"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and why in err and "recording.h5" in err


def test_a_good_recording_still_reads(tmp_path):
    from bctoolkit.sim.replay import read_recording

    rec = read_recording(_recording(tmp_path / "ok.h5"))
    kinds = [k for k, _ in rec["events"]]
    assert kinds == ["depth", "probe"]
    np.testing.assert_array_equal(rec["events"][0][1].depth, METRES)


# ----------------------------------------------------------------------------- repo_path
def test_foundationpose_repo_path_is_appended_not_prepended(tmp_path):
    from bctoolkit.estimators.foundationpose import load_foundationpose

    before = list(sys.path)
    try:
        with pytest.raises(NotAvailableError):
            load_foundationpose(str(tmp_path))
        assert sys.path[-1] == str(tmp_path) and sys.path[0] != str(tmp_path)
    finally:
        sys.path[:] = before


def test_depth_noise_range_must_be_ordered():
    from bctoolkit.sim.noise import DepthNoiseConfig

    with pytest.raises(ConfigError, match=r"min_range \(0.6 m\) must be below max_range"):
        validate(DepthNoiseConfig, {"min_range": 0.6, "max_range": 0.5})
