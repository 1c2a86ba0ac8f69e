"""The hold-out check: sweep manifests, crafted overlaps that fail, disjoint sets that pass,
missing manifests, yaw modulo the part's symmetry, and the shipped table vs tuning sweeps."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest
import yaml
from conftest import FAKE_FILE, fake_episode
from typer.testing import CliRunner

from bctoolkit.cli import app
from bctoolkit.core.config import validate
from bctoolkit.experiments.ablation import SweepConfig, expand, load_sweep, run_sweep
from bctoolkit.experiments.holdout import (
    MANIFEST_FILE,
    HoldoutError,
    holdout_check,
    pose_distances,
    read_manifest,
    sweep_manifest,
)
from bctoolkit.experiments.report import write_report

REPO = Path(__file__).resolve().parents[1]


def _scenario(x, y, theta, seed, geometry="rect", order=1):
    return {"geometry": geometry, "symmetry_order": order, "X_WO": [x, y, theta], "seed": seed}


def _manifest(*scenarios, path="m.json"):
    return {"sweep": "s", "path": path, "scenarios": list(scenarios)}


def test_pose_within_both_tolerances_fails():
    table = _manifest(_scenario(0.55, 0.0, 0.5, 0), _scenario(0.56, 0.0, 0.5, 1))
    tuning = _manifest(_scenario(0.5515, 0.0, 0.5 + math.radians(1.5), 100), path="t.json")
    c = holdout_check(table, [tuning])
    assert c["passed"] is False and c["n_overlaps"] == 1 and c["shared_seeds"] == []
    assert c["min_pos_mm"] == pytest.approx(1.5) and c["min_yaw_deg"] == pytest.approx(1.5)
    assert c["overlaps"][0]["table"]["seed"] == 0 and c["manifests"] == ["t.json"]


@pytest.mark.parametrize("dx_mm, dyaw_deg", [(2.5, 0.0), (0.0, 2.5)])
def test_pose_close_in_one_coordinate_only_passes(dx_mm, dyaw_deg):
    table = _manifest(_scenario(0.55, 0.0, 0.5, 0))
    tuning = _manifest(_scenario(0.55 + dx_mm * 1e-3, 0.0, 0.5 + math.radians(dyaw_deg), 100))
    c = holdout_check(table, [tuning])
    assert c["passed"] is True and c["n_overlaps"] == 0
    assert c["closest"]["pos_mm"] == pytest.approx(dx_mm)


def test_shared_seed_fails_even_far_apart():
    table = _manifest(_scenario(0.55, 0.0, 0.5, 3))
    tuning = _manifest(_scenario(0.50, 0.02, -2.0, 3))
    c = holdout_check(table, [tuning])
    assert c["passed"] is False and c["shared_seeds"] == [3] and c["n_overlaps"] == 0


def test_yaw_is_compared_modulo_the_shared_symmetry():
    a = [_scenario(0.55, 0.0, 0.1, 0, order=2)]
    b2 = [_scenario(0.55, 0.0, 0.1 + math.pi, 1, order=2)]  # the same pose of a C2 part
    b1 = [_scenario(0.55, 0.0, 0.1 + math.pi, 1, order=1)]  # shared symmetry: none
    assert pose_distances(a, b2)[1][0, 0] == pytest.approx(0.0, abs=1e-9)
    assert pose_distances(a, b1)[1][0, 0] == pytest.approx(180.0)
    assert holdout_check(_manifest(*a), [_manifest(*b2)])["passed"] is False
    assert holdout_check(_manifest(*a), [_manifest(*b1)])["passed"] is True


def test_missing_or_bad_manifest_is_a_typed_error_naming_path_and_fix(tmp_path):
    with pytest.raises(HoldoutError, match=f"{tmp_path / 'nope' / MANIFEST_FILE} does not "
                                           "exist: run the tuning sweep"):
        read_manifest(tmp_path / "nope")
    (tmp_path / "bad.json").write_text("{\"scenarios\": 3}")
    with pytest.raises(HoldoutError, match="bad.json is not a sweep manifest"):
        read_manifest(tmp_path / "bad.json")


# ----------------------------------------------------------------------------- sweeps
def _sweep(name, pose_seed, seeds, **over) -> dict:
    base = fake_episode()
    base["estimator"]["num_particles"] = 100
    base["vision"] = {"frames": 1}
    base["budget"] = {"probes": 1}
    d = {"name": name, "base": base,
         "variants": {"BC-IG": {"estimator": {"kind": "fake_pf", "num_particles": 100},
                                "policy": {"kind": "fake_first"}},
                      "BCv-SMC": {"estimator": {"kind": "fake_pf", "num_particles": 100},
                                  "vision_only": True}},
         "geometries": ["fake_square"], "poses": {"count": 2, "seed": pose_seed},
         "seeds": seeds, "executor": {"kind": "local", "start_method": "inline"},
         "plugin_modules": [FAKE_FILE]}
    d.update(over)
    return d


def test_sweep_writes_a_manifest_of_its_scenarios(tmp_path):
    sw = validate(SweepConfig, _sweep("tune", 12, [50, 51]))
    run_sweep(sw, tmp_path, progress=False)
    m = json.loads((tmp_path / MANIFEST_FILE).read_text())
    jobs = expand(sw, ".", tmp_path)
    assert m["sweep"] == "tune" and m["num_jobs"] == len(jobs) == 8
    assert isinstance(m["code"], str) and m["code"]
    assert len(m["scenarios"]) == 4  # 1 geometry x 2 poses x 2 seeds, shared by 2 methods
    assert len({s["hash"] for s in m["scenarios"]}) == 4
    want = {(tuple(j["config"]["scenario"]["hole_pose"]), j["seed"]) for j in jobs}
    assert {(tuple(s["X_WO"]), s["seed"]) for s in m["scenarios"]} == want
    assert {s["geometry"] for s in m["scenarios"]} == {"fake_square"}
    assert {s["symmetry_order"] for s in m["scenarios"]} == {2}  # FakeSquare declares C2


def _run_pair(tmp_path, table_pose_seed, table_seeds, explicit=None):
    tune = tmp_path / "tune"
    run_sweep(validate(SweepConfig, _sweep("tune", 12, [50])), tune, progress=False)
    table = tmp_path / "table"
    over = {"protocol": {"tuning_manifests": [str(tune)]}}
    if explicit is not None:
        over["poses"] = {"explicit": explicit}
    run_sweep(validate(SweepConfig, _sweep("table", table_pose_seed, table_seeds, **over)),
              table, base_dir=tmp_path, progress=False)
    return tune, table


def test_disjoint_table_passes_and_names_the_manifest(tmp_path):
    tune, table = _run_pair(tmp_path, 2026, [0])
    md = write_report(table, figures=False).read_text()
    assert "**Hold-out: passed.**" in md
    assert f"Every parameter was tuned only on the scenarios of `{tune / MANIFEST_FILE}`" in md
    head = json.loads((table / "headline.json").read_text())
    assert head["holdout"]["passed"] is True and head["holdout"]["min_pos_mm"] > 0


def test_a_manifest_named_twice_is_read_once(tmp_path):
    tune, table = _run_pair(tmp_path, 2026, [0])
    # the sweep config names the directory, --holdout its manifest.json
    md = write_report(table, figures=False, holdout=[tune / MANIFEST_FILE]).read_text()
    line = next(x for x in md.splitlines() if x.startswith("- **Hold-out: passed.**"))
    assert line.count("manifest.json") == 1, line
    head = json.loads((table / "headline.json").read_text())
    assert head["holdout"]["tuning_sweeps"] == ["tune"]


def test_one_manifest_at_two_paths_counts_once(tmp_path):
    """A copy of the tuning manifest elsewhere (a worktree's and the committed one) is the same
    tuning set: its scenarios are counted once and its sweep listed once."""
    tune, table = _run_pair(tmp_path, 2026, [0])
    copy = tmp_path / "copy" / MANIFEST_FILE
    copy.parent.mkdir()
    shutil.copy(tune / MANIFEST_FILE, copy)
    n = len(json.loads(copy.read_text())["scenarios"])
    write_report(table, figures=False, holdout=[copy])
    head = json.loads((table / "headline.json").read_text())
    assert head["holdout"]["n_tuning"] == n and head["holdout"]["tuning_sweeps"] == ["tune"]
    assert head["holdout"]["manifests"] == [str(copy)]  # the one named on the command line


def test_a_relative_manifest_in_sweep_yaml_reads_against_the_directory(tmp_path):
    """sweep.yaml's recorded tuning manifest may be relative to the sweep directory (how a
    committed results directory points at the committed tuning manifest); jobs.json absent,
    the job count comes from sweep.yaml."""
    tune, table = _run_pair(tmp_path, 2026, [0])
    sw = yaml.safe_load((table / "sweep.yaml").read_text())
    sw["resolved"]["tuning_manifests"] = ["../tune/manifest.json"]
    (table / "sweep.yaml").write_text(yaml.safe_dump(sw))
    n_jobs = len(json.loads((table / "jobs.json").read_text()))
    (table / "jobs.json").unlink()
    md = write_report(table, figures=False).read_text()
    assert f"tuned only on the scenarios of `{tmp_path / 'tune' / MANIFEST_FILE}`" in md
    assert f"(of {n_jobs} in the sweep)" in md


def test_overlapping_table_fails_the_report_and_the_cli(tmp_path):
    tune = tmp_path / "tune"
    run_sweep(validate(SweepConfig, _sweep("tune", 12, [50])), tune, progress=False)
    X = json.loads((tune / MANIFEST_FILE).read_text())["scenarios"][0]["X_WO"]
    near = [X[0] + 1e-3, X[1], X[2] + math.radians(1.0)]  # 1 mm, 1° from a tuning pose
    table = tmp_path / "table"
    run_sweep(validate(SweepConfig, _sweep("table", 2026, [0], poses={"explicit": [near]})),
              table, progress=False)
    r = CliRunner().invoke(app, ["report", str(table), "--holdout", str(tune)])
    assert r.exit_code == 3, r.output
    assert "hold-out check FAILED: 1 table scenarios within 2 mm and 2°" in r.output
    md = (table / "report.md").read_text()
    assert "**Hold-out: FAILED.**" in md and "tuned only on" not in md
    # without --holdout (and none in the sweep config) nothing is checked, nothing claimed
    r = CliRunner().invoke(app, ["report", str(table)])
    assert r.exit_code == 0 and "Hold-out: not checked" in (table / "report.md").read_text()


def test_shared_seed_from_the_sweep_config_fails(tmp_path):
    _, table = _run_pair(tmp_path, 2026, [50])
    write_report(table, figures=False)
    head = json.loads((table / "headline.json").read_text())
    assert head["holdout"]["passed"] is False and head["holdout"]["shared_seeds"] == [50]


def test_ablate_exits_3_when_its_tuning_manifest_overlaps(tmp_path):
    tune = tmp_path / "tune"
    run_sweep(validate(SweepConfig, _sweep("tune", 12, [50])), tune, progress=False)
    cfg = tmp_path / "table.yaml"
    cfg.write_text(yaml.safe_dump(_sweep("table", 2026, [50],
                                         protocol={"tuning_manifests": ["tune"]})))
    r = CliRunner().invoke(app, ["ablate", str(cfg), "--out", str(tmp_path / "table")])
    assert r.exit_code == 3, r.output
    assert "hold-out check FAILED" in r.output and "shared seeds [50]" in r.output


def test_missing_manifest_in_the_cli_names_path_and_fix(tmp_path):
    _, table = _run_pair(tmp_path, 2026, [0])
    r = CliRunner().invoke(app, ["report", str(table), "--holdout", str(tmp_path / "gone")])
    assert r.exit_code == 1
    assert f"{tmp_path / 'gone' / MANIFEST_FILE} does not exist" in r.output
    assert "bctoolkit ablate configs/tuning.yaml" in r.output


def test_sweep_dir_without_manifest_is_read_from_its_results(tmp_path):
    tune = tmp_path / "tune"
    run_sweep(validate(SweepConfig, _sweep("tune", 12, [50])), tune, progress=False)
    want = json.loads((tune / MANIFEST_FILE).read_text())["scenarios"]
    (tune / MANIFEST_FILE).unlink()  # as a sweep run before manifests were written
    m = read_manifest(tune)
    assert "built from results.jsonl" in m["path"]
    key = ("geometry", "X_WO", "seed", "symmetry_order")
    assert sorted(tuple(map(str, (s[k] for k in key))) for s in m["scenarios"]) == \
        sorted(tuple(map(str, (s[k] for k in key))) for s in want)


def test_ablate_with_a_missing_tuning_manifest_fails_before_any_episode(tmp_path):
    sw = _sweep("table", 2026, [0], protocol={"tuning_manifests": ["no/such/dir"]})
    with pytest.raises(HoldoutError, match="no/such/dir/manifest.json does not exist"):
        run_sweep(validate(SweepConfig, sw), tmp_path / "t", base_dir=tmp_path, progress=False)
    assert not (tmp_path / "t" / "results.jsonl").exists()


def test_shipped_table_sweeps_are_held_out_from_the_tuning_sweep():
    tune, tdir = load_sweep(REPO / "configs" / "tuning.yaml")
    tuning = sweep_manifest(tune.name, expand(tune, tdir, None))
    for name in ("table1", "table1_small"):
        sw, bdir = load_sweep(REPO / "configs" / f"{name}.yaml")
        c = holdout_check(sweep_manifest(sw.name, expand(sw, bdir, None)), [tuning])
        assert c["passed"] is True, (name, c["closest"], c["shared_seeds"])
        assert c["n_table"] == len(sw.geometries) * sw.poses.count * len(sw.seeds)


def test_committed_tuning_manifest_is_the_tuning_sweep_and_the_tables_name_it():
    """results/tuning/manifest.json holds exactly configs/tuning.yaml's scenarios (by hash),
    and both table sweeps check against it and pass."""
    tune, tdir = load_sweep(REPO / "configs" / "tuning.yaml")
    expected = {s["hash"] for s in sweep_manifest(tune.name, expand(tune, tdir, None))["scenarios"]}
    committed = read_manifest(REPO / "results" / "tuning" / "manifest.json")
    assert {s["hash"] for s in committed["scenarios"]} == expected and len(expected) == 150
    for name in ("table1", "table1_small"):
        sw, bdir = load_sweep(REPO / "configs" / f"{name}.yaml")
        assert [str((bdir / m).resolve()) for m in sw.protocol.tuning_manifests] == [
            str(REPO / "results" / "tuning" / "manifest.json")]
        c = holdout_check(sweep_manifest(sw.name, expand(sw, bdir, None)), [committed])
        assert c["passed"] is True, (name, c["closest"])


def test_tuning_manifests_key_is_documented():
    text = (REPO / "configs" / "README.md").read_text()
    assert "tuning_manifests" in text and "--holdout" in text
    assert yaml.safe_load((REPO / "configs" / "table1.yaml").read_text())["protocol"]
