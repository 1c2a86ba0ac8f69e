"""The paper preset (configs/presets/paper.yaml): every deviation off, layered the same way by
``bctoolkit run --preset`` and by a sweep variant's ``preset:``; the eq. 16 / 19 step prior."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bctoolkit.core.actions import PoseBounds
from bctoolkit.core.config import EpisodeConfig, load_config
from bctoolkit.core.errors import ConfigError
from bctoolkit.core.observations import CameraIntrinsics, DepthObservation
from bctoolkit.estimators.smc import SMCEstimator
from bctoolkit.experiments.presets import load_preset, preset_overrides

ROOT = Path(__file__).resolve().parent.parent
PRESET = ROOT / "configs" / "presets" / "paper.yaml"


def _paper_episode(*extra) -> EpisodeConfig:
    ov = preset_overrides(load_preset(PRESET)) + list(extra)
    return load_config(EpisodeConfig, ROOT / "configs" / "episode.yaml", ov)


def test_preset_sets_the_papers_literal_values():
    cfg = _paper_episode()
    est, joint = cfg.estimator, cfg.estimator.joint_likelihood
    assert (est.beta_depth, est.beta_contact, est.mh_jump_prob) == (1.0, 1.0, 0.0)
    assert (est.step_prior, est.mh_target, est.point_estimate) == ("p0", "likelihood", "mean")
    assert est.weight_correction and est.mh_sweeps_contact == 0
    assert joint["contact_mode"] == "centroid" and joint["p_out"] == 0.0
    assert joint["slip_overhang"] is None and joint["evidence"]["sigma_rho"] == 1.0
    assert 1.0 / (2.0 * joint["sigma_c"] ** 2) == pytest.approx(1.0)  # eq. 8 with no temperature
    assert cfg.scenario.world.depth_at_probe_end is True
    assert len(cfg.policy.candidates.dtheta) == 3 and 0.0 in cfg.policy.candidates.dtheta
    assert cfg.policy.ig_depth is True  # Alg. 1 line 6
    # the episode file's own keys the preset does not touch survive; --set wins over the preset
    assert cfg.estimator.num_particles == 2000 and cfg.budget.probes == 12
    assert est.sampler == "sir" and cfg.policy.candidates.source == "local"
    assert cfg.stop.rule == "policy" and (cfg.insert.max_attempts, cfg.insert.recovery) == (
        1, "none")
    assert _paper_episode("estimator.beta_depth=4").estimator.beta_depth == 4.0


def test_defaults_are_not_the_preset():
    """Without the preset nothing changes: the toolkit's defaults keep every deviation."""
    cfg = load_config(EpisodeConfig, ROOT / "configs" / "episode.yaml", [])
    assert cfg.estimator.step_prior == "smoothed" and cfg.estimator.beta_depth == 32.0
    assert cfg.scenario.world.depth_at_probe_end is False
    assert cfg.policy.ig_depth is False


def test_sweep_variant_preset_matches_run_preset(tmp_path):
    from bctoolkit.experiments.ablation import expand, load_sweep

    (tmp_path / "presets").mkdir()
    (tmp_path / "presets" / "paper.yaml").write_text(PRESET.read_text())
    (tmp_path / "episode.yaml").write_text((ROOT / "configs" / "episode.yaml").read_text())
    (tmp_path / "s.yaml").write_text(
        "name: s\nbase: episode.yaml\nvariants:\n"
        "  BC-IG: {policy: {kind: info_gain}}\n"
        "  BC-IG (paper): {preset: presets/paper.yaml, policy: {kind: info_gain},"
        " estimator: {num_particles: 300}}\n"
        "poses: {count: 1, seed: 7}\nseeds: [100]\n")
    sweep, base_dir = load_sweep(tmp_path / "s.yaml")
    jobs = {j["method"]: j["config"] for j in expand(sweep, base_dir)}
    paper, tuned = jobs["BC-IG (paper)"], jobs["BC-IG"]
    run = _paper_episode("estimator.num_particles=300").model_dump(mode="json")
    assert paper["estimator"] == run["estimator"] and paper["policy"] == run["policy"]
    assert paper["scenario"]["world"] == run["scenario"]["world"]
    assert tuned["estimator"]["step_prior"] == "smoothed"


def test_sweep_preset_may_not_set_sweep_keys(tmp_path):
    from bctoolkit.experiments.ablation import expand, load_sweep

    (tmp_path / "p.yaml").write_text("scenario: {geometry: {kind: arch}}\n")
    (tmp_path / "s.yaml").write_text("variants:\n  A: {preset: p.yaml}\n")
    sweep, base_dir = load_sweep(tmp_path / "s.yaml")
    with pytest.raises(ConfigError, match="scenario.geometry"):
        expand(sweep, base_dir)
    with pytest.raises(ConfigError, match="no such file"):
        load_preset(tmp_path / "missing.yaml")


class _PeakThenFlat:
    """First call: a sharp peak at the origin (σ 0.5 mm); afterwards log L = 0, so the weights
    are the step prior over the proposal alone."""

    def __init__(self):
        self.calls = 0

    def log_likelihood(self, poses, obs, action=None):
        self.calls += 1
        if self.calls == 1:
            return -0.5 * np.sum(poses[:, :2] ** 2, axis=1) / 5e-4**2
        return np.zeros(len(poses))


def _spread_after_flat_update(step_prior: str) -> float:
    bounds = PoseBounds(np.array([-0.01, -0.01, -math.pi]), np.array([0.01, 0.01, math.pi]))
    cfg = SMCEstimator.Config(sampler="sir", beta_depth=1.0, step_prior=step_prior, mh_sweeps=0,
                              num_particles=4000, alpha=0.2, kernel_sigma=[1e-4, 1e-4, 0.01])
    est = SMCEstimator(cfg, None, depth_likelihood=_PeakThenFlat())
    est.reset(bounds, np.random.default_rng(0))
    depth = DepthObservation(np.ones((4, 4)), CameraIntrinsics.from_fov(4, 4, 0.6), np.eye(4))
    est.update(depth)  # b_1: concentrated at the origin
    est.update(depth)  # flat L: the belief is the step prior, as π_k's samples represent it
    b = est.belief()
    return float(np.sqrt(np.sum(b.weights * np.sum(b.poses[:, :2] ** 2, axis=1))))


def test_step_prior_p0_weights_by_the_uniform_prior():
    """Flat L: with p = p_0 (eq. 16 as printed) the weights p_0/π_k undo the proposal and
    the particles spread over X (RMS radius of the uniform on ±10 mm: 8.2 mm); with the
    smoothed previous belief they stay where it was (≈ 0.5 mm)."""
    uniform_rms = math.sqrt(2 * 0.02**2 / 12)
    assert _spread_after_flat_update("p0") == pytest.approx(uniform_rms, rel=0.15)
    assert _spread_after_flat_update("smoothed") < 1e-3


@pytest.mark.slow
def test_paper_preset_runs_one_episode_end_to_end(tmp_path):
    from typer.testing import CliRunner

    from bctoolkit.cli import app

    res = CliRunner().invoke(app, [
        "run", str(ROOT / "configs" / "episode.yaml"), "--preset", str(PRESET),
        "--set", "estimator.num_particles=200", "--set", "estimator.mh_sweeps=1",
        "--set", "vision.frames=1", "--set", "budget.probes=1",
        "--set", "policy.top_k=16", "--out", str(tmp_path / "ep")])
    assert res.exit_code == 0, res.output
    import yaml
    resolved = yaml.safe_load((tmp_path / "ep" / "resolved_config.yaml").read_text())
    assert resolved["estimator"]["step_prior"] == "p0"
    assert resolved["scenario"]["world"]["depth_at_probe_end"] is True
    assert resolved["policy"]["ig_depth"] is True
    import json
    ep = json.loads((tmp_path / "ep" / "episode.json").read_text())
    assert len([s for s in ep["steps"] if s.get("phase") == "contact"]) == 1


@pytest.mark.parametrize("name", ["table1", "table1_small"])
def test_table_sweeps_have_the_paper_row_and_both_icp_rows(name):
    from bctoolkit.experiments.ablation import expand, load_sweep

    sweep, base_dir = load_sweep(ROOT / "configs" / f"{name}.yaml")
    cfg = {j["method"]: j["config"] for j in expand(sweep, base_dir)}
    assert cfg["BC-IG (paper)"]["estimator"]["step_prior"] == "p0"
    assert cfg["BC-IG (paper)"]["scenario"]["world"]["depth_at_probe_end"] is True
    assert cfg["BC-IG"]["estimator"]["step_prior"] == "smoothed"
    # the same budgets for the tuned and the paper BC-IG
    for key in ("num_particles", "mh_sweeps"):
        assert cfg["BC-IG (paper)"]["estimator"][key] == cfg["BC-IG"]["estimator"][key]
    assert cfg["RANSAC+ICP"]["estimator"]["kind"] == "ransac_icp"
    assert cfg["Planar ICP"]["estimator"]["kind"] == "planar_icp"
    assert {"RANSAC+ICP", "Planar ICP"} <= set(sweep.report.others)
