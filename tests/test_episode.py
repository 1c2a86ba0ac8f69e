"""Episode runner on fake plugins: outputs, known-answer metrics, determinism, phases, CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml
from conftest import fake_episode  # the fakes are registered by conftest

from bctoolkit.core.config import EpisodeConfig, validate
from bctoolkit.core.pose import wrap_yaw
from bctoolkit.experiments.episode import run_episode
from bctoolkit.experiments.summary import SUMMARY_KEYS, seed_streams


def _cfg(**over):
    return validate(EpisodeConfig, fake_episode(**over))


def test_episode_outputs_and_known_answers(tmp_path):
    run_episode(_cfg(), tmp_path, figures=True)
    for f in ("resolved_config.yaml", "episode.json", "summary.json", "particles.npz",
              "convergence.png", "belief_depth.png"):
        assert (tmp_path / f).is_file(), f
    s = json.loads((tmp_path / "summary.json").read_text())
    for k in SUMMARY_KEYS:
        assert k in s, k
    plugins = (s["estimator"], s["policy"], s["geometry"], s["seed"])
    assert plugins == ("fake_pf", "fake_first", "fake_square", 0)
    # steps: prior + 2 frames + 3 probes
    steps = json.loads((tmp_path / "episode.json").read_text())["steps"]
    assert [st["phase"] for st in steps] == ["prior", "vision", "vision",
                                             "contact", "contact", "contact"]
    assert s["num_probes"] == 3
    # known answers: position and rotation errors of the final estimate
    est, gt = np.array(s["estimate"]), np.array(s["hole_pose"])
    np.testing.assert_allclose(gt, [0.551, -0.002, 0.4])
    assert s["pos_err_m"] == pytest.approx(math.hypot(*(est[:2] - gt[:2])), abs=1e-12)
    assert s["rot_err_rad"] == pytest.approx(abs(wrap_yaw(est[2] - gt[2])), abs=1e-9)
    sym = min(abs(wrap_yaw(est[2] - gt[2] - a)) for a in (0.0, math.pi))
    assert s["rot_err_sym_rad"] == pytest.approx(sym, abs=1e-9)
    assert s["add_s_m"] <= s["add_m"] + 1e-12
    # the fake contact readings are precise: the final estimate is close and inserts
    assert s["pos_err_m"] < 2e-3 and s["inserted"] is True
    assert s["probes_to_add_s_2mm"] is not None and 0 <= s["probes_to_add_s_2mm"] <= 3
    # resolved config round-trips and equals the input
    again = validate(EpisodeConfig, yaml.safe_load((tmp_path / "resolved_config.yaml").read_text()))
    assert again == _cfg()
    # particle log: one row per step, K = 64 by default
    with np.load(tmp_path / "particles.npz") as z:
        assert z["particles_poses"].shape == (6, 64, 3)
        assert z["vision_depth"].shape == (4, 4)
        assert int(z["vision_step"]) == 2


def test_episode_deterministic_and_seeded():
    a = run_episode(_cfg()).summary
    b = run_episode(_cfg()).summary
    c = run_episode(_cfg(seed=1)).summary
    assert a["estimate"] == b["estimate"] and a["add_s_m"] == b["add_s_m"]
    assert a["estimate"] != c["estimate"]


def test_seed_streams_independent():
    r1, r2 = seed_streams(3), seed_streams(3)
    x = {k: g.random(4) for k, g in r1.items()}
    assert all(np.array_equal(x[k], r2[k].random(4)) for k in x)
    assert not np.array_equal(x["world"], x["estimator"])


def test_vision_only_and_zero_budget_skip_contact():
    vision_only = {"kind": "fake_pf", "num_particles": 200, "vision_only": True}
    s = run_episode(_cfg(estimator=vision_only)).summary
    assert s["num_probes"] == 0 and s["stop_reason"] == "vision_only_estimator"
    s = run_episode(_cfg(budget={"probes": 0})).summary
    assert s["num_probes"] == 0 and s["stop_reason"] == "no_probe_budget"
    assert s["add_s_m"] == s["vision_add_s_m"]


def test_world_failure_raises_and_closes():
    with pytest.raises(RuntimeError, match="fake world failure in probe"):
        run_episode(_cfg(scenario={**fake_episode()["scenario"],
                                   "world": {"kind": "fake_world", "fail_on": "probe"}}))


def test_cli_run_with_overrides(tmp_path):
    from typer.testing import CliRunner

    from bctoolkit.cli import app

    cfg = tmp_path / "ep.yaml"
    cfg.write_text(yaml.safe_dump(fake_episode()))
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["run", str(cfg), "--set", "budget.probes=1",
                                 "--set", "vision.frames=1", "--set", "seed=5", "--out", str(out)])
    assert r.exit_code == 0, r.output
    s = json.loads((out / "summary.json").read_text())
    assert s["num_probes"] == 1 and s["vision_frames"] == 1 and s["seed"] == 5
    assert "ADD-S" in r.output and str(out) in r.output
    # a typo in a key is a readable error, exit 1, no traceback
    r = CliRunner().invoke(app, ["run", str(cfg), "--set", "budget.probez=1", "--out", str(out)])
    assert r.exit_code == 1 and "probez" in r.output and "Traceback" not in r.output


def test_diagnose_likelihood_at_truth(tmp_path):
    from bctoolkit.experiments.diagnose import likelihood_at_truth

    run_episode(_cfg(), tmp_path, figures=False, record=True)
    assert (tmp_path / "recording.h5").is_file()
    good = likelihood_at_truth(tmp_path, n=500, depth_cfg={"kind": "fake_reading"},
                               contact_cfg={"kind": "fake_reading"})
    assert [r["type"] for r in good] == ["depth", "depth", "probe", "probe", "probe"]
    assert all(r["frac_above_truth"] < 0.05 for r in good)
    # a model that contradicts the world ranks the truth near the bottom on every probe
    bad = likelihood_at_truth(tmp_path, n=500, depth_cfg={"kind": "fake_reading"},
                              contact_cfg={"kind": "fake_reading", "flip": True})
    assert all(r["frac_above_truth"] > 0.5 for r in bad if r["type"] == "probe")


@pytest.mark.parametrize("kind", ["fake_square", "ellipse", "rectangle_teeth"])
def test_add_s_is_zero_for_symmetric_flips(kind):
    from bctoolkit.core.config import build
    from bctoolkit.experiments.summary import Scorer

    g = build("geometry", {"kind": kind})
    sc = Scorer(g, g.block_height, np.random.default_rng(0))
    gt = np.array([0.55, 0.01, 0.3])
    assert len(sc.points) == 1024 // len(sc.symmetry) * len(sc.symmetry)
    flips = np.array([gt + [0, 0, s] for s in sc.symmetry])
    e = sc.errors(flips, gt)
    np.testing.assert_allclose(e["add_s_m"], 0.0, atol=1e-9)
    np.testing.assert_allclose(e["rot_err_sym_rad"], 0.0, atol=1e-6)
    # a real error is not hidden: 1 mm off gives ADD-S within (0, 1 mm]
    e1 = sc.one(gt + [0.001, 0, 0], gt)
    assert 0 < e1["add_s_m"] <= 0.001 + 1e-12 and e1["add_m"] == pytest.approx(0.001)
    if len(sc.symmetry) == 1:  # no symmetry: a half turn is a large ADD-S
        assert sc.one(gt + [0, 0, np.pi], gt)["add_s_m"] > 0.001
