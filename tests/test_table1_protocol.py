"""configs/table1.yaml is the full protocol: it loads and expands (without running) to every
method x 5 geometries x 20 poses x 5 seeds on the realistic world; the compact step log."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

from bctoolkit.experiments.ablation import expand, load_sweep, step_records

REPO = Path(__file__).resolve().parents[1]
METHODS = ["BC-IG", "BC-IG (paper)", "BC-MAP", "BC-TS", "Man-UKF", "GTSAM", "BCv-SMC",
           "BCv-PF", "RANSAC+ICP", "Planar ICP", "KISS-ICP", "FP"]
GEOMETRIES = ["rectangle", "ellipse", "rectangle_teeth", "ellipse_teeth", "arch"]


@pytest.fixture(scope="module")
def table1():
    sweep, base_dir = load_sweep(REPO / "configs" / "table1.yaml")
    return sweep, expand(sweep, base_dir, None)


def test_table1_expands_to_the_full_protocol(table1):
    sweep, jobs = table1
    assert list(sweep.variants) == METHODS
    assert len(jobs) == 12 * 5 * 20 * 5 == 6000
    per_method = Counter(j["method"] for j in jobs)
    assert per_method == {m: 500 for m in METHODS}
    assert Counter(j["geometry"] for j in jobs) == {g: 1200 for g in GEOMETRIES}
    assert {j["seed"] for j in jobs} == {0, 1, 2, 3, 4}
    assert {j["pose_index"] for j in jobs} == set(range(20))
    assert (sweep.poses.seed, sweep.protocol.tuning.pose_seed) == (2026, 7)
    assert len({j["key"] for j in jobs}) == 6000


def test_table1_methods_run_what_their_names_say(table1):
    _, jobs = table1
    first = {}
    for j in jobs:
        first.setdefault(j["method"], j["config"])
    for cfg in first.values():
        assert cfg["scenario"]["world"]["kind"] == "drake_iiwa"
        assert cfg["scenario"]["world"]["profile"] == "realistic"
    kinds = {m: c["estimator"]["kind"] for m, c in first.items()}
    assert kinds == {"BC-IG": "smc", "BC-IG (paper)": "smc", "BC-MAP": "smc", "BC-TS": "smc",
                     "Man-UKF": "manifold_ukf", "GTSAM": "gtsam", "BCv-SMC": "smc",
                     "BCv-PF": "pf", "RANSAC+ICP": "ransac_icp", "Planar ICP": "planar_icp",
                     "KISS-ICP": "kiss_icp", "FP": "foundationpose"}
    assert {m: c["policy"]["kind"] for m, c in first.items()
            if m in ("BC-IG", "BC-MAP", "BC-TS")} == {"BC-IG": "info_gain", "BC-MAP": "map",
                                                      "BC-TS": "thompson"}
    vision_only = {m for m in first if first[m]["budget"]["probes"] == 0}
    assert vision_only == {"BCv-SMC", "BCv-PF", "RANSAC+ICP", "Planar ICP", "KISS-ICP", "FP"}
    assert first["BC-IG (paper)"] != first["BC-IG"]  # the paper preset changes something


def test_table1_keeps_a_compact_step_log_and_names_its_tuning_manifest(table1):
    sweep, _ = table1
    assert sweep.step_log == "compact"
    assert sweep.protocol.tuning_manifests == ["../results/tuning/manifest.json"]


def test_compact_step_log_keeps_the_errors_to_4_digits():
    step = {"index": 3, "phase": "contact", "probe": 2, "add_s_m": 0.0012345678,
            "pos_err_m": 0.00098765, "rot_err_rad": 0.5, "rot_err_sym_rad": 0.0,
            "add_m": None, "action": [1.0, 2.0], "update_s": 0.3,
            "belief": {"ess": 10.0, "entropy": 1.0}}
    full, compact = step_records([step], "full")[0], step_records([step], "compact")[0]
    assert full["action"] == [1.0, 2.0] and full["belief"] == {"ess": 10.0, "entropy": 1.0}
    assert compact == {"index": 3, "phase": "contact", "probe": 2, "add_s_m": 0.001235,
                       "pos_err_m": 0.0009877, "rot_err_rad": 0.5, "rot_err_sym_rad": 0.0,
                       "add_m": None}
